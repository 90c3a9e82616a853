// Implementation of the option parser, the command table and the progress bar (see cli.h).
#include "apps/cli.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <unistd.h>

#include "lib/core/check.h"
#include "lib/io/io_util.h"
#ifdef _OPENMP
#include <omp.h>
#endif

namespace lsf::app {

std::vector<Command>& command_table() {
    static std::vector<Command> table;
    return table;
}

Args::Args(int argc, char** argv, std::set<std::string> valued, std::set<std::string> flags) {
    command_ = argc > 0 ? argv[0] : "";
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        if (a.size() > 2 && a.rfind("--", 0) == 0) {
            std::string key = a, val;
            bool has_val = false;
            if (auto eq = a.find('='); eq != std::string::npos) {
                key = a.substr(0, eq);
                val = a.substr(eq + 1);
                has_val = true;
            }
            if (valued.count(key)) {
                if (!has_val) {
                    LSF_CHECK(i + 1 < argc, "%s: option %s needs a value", command_.c_str(), key.c_str());
                    val = argv[++i];
                }
                values_.emplace(key, val);
            } else if (flags.count(key)) {
                LSF_CHECK(!has_val, "%s: option %s takes no value", command_.c_str(), key.c_str());
                flags_given_.insert(key);
            } else {
                LSF_FAIL("%s: unknown option %s (see lsf %s --help)", command_.c_str(), key.c_str(),
                         command_.c_str());
            }
        } else {
            positional_.push_back(a);
        }
    }
}

bool Args::has(const std::string& key) const { return values_.count(key) || flags_given_.count(key); }

namespace {
// Option values parse with io_util's strict parse_int / parse_double (the whole token, no
// overflow), which like strtoll / strtod skip leading blanks: an option value may not start with one.
bool no_leading_blank(const std::string& s) { return !s.empty() && !std::isspace((unsigned char)s[0]); }

std::string quoted_values(const std::multimap<std::string, std::string>& m, const std::string& key) {
    std::string s;
    auto [b, e] = m.equal_range(key);
    for (auto it = b; it != e; ++it) s += (s.empty() ? "'" : ", '") + it->second + "'";
    return s;
}
}  // namespace

std::string Args::str(const std::string& key) const {
    auto it = values_.find(key);
    LSF_CHECK(it != values_.end(), "%s: missing required option %s", command_.c_str(), key.c_str());
    LSF_CHECK(values_.count(key) == 1, "%s: option %s given %zu times (%s); it takes one value", command_.c_str(),
              key.c_str(), values_.count(key), quoted_values(values_, key).c_str());
    return it->second;
}
std::string Args::str(const std::string& key, const std::string& def) const {
    return values_.count(key) ? str(key) : def;
}
std::vector<std::string> Args::all(const std::string& key) const {
    std::vector<std::string> out;
    auto [b, e] = values_.equal_range(key);
    for (auto it = b; it != e; ++it) out.push_back(it->second);
    return out;
}
long long Args::integer(const std::string& key, long long lo, long long hi) const {
    const std::string s = str(key);
    long long v = 0;
    LSF_CHECK(no_leading_blank(s) && parse_int(s, &v) && v >= lo && v <= hi,
              "%s: option %s expects an integer in [%lld, %lld], got '%s'", command_.c_str(), key.c_str(), lo, hi,
              s.c_str());
    return v;
}
long long Args::integer(const std::string& key, long long def, long long lo, long long hi) const {
    return has(key) ? integer(key, lo, hi) : def;
}
namespace {
double number_in(const Args& a, const std::string& key, double lo, double hi, bool lo_open) {
    const std::string s = a.str(key);
    double v = NAN;
    const bool parsed = no_leading_blank(s) && parse_double(s, &v);
    const bool in_range = (lo_open ? v > lo : v >= lo) && v <= hi;
    LSF_CHECK(parsed && std::isfinite(v) && in_range, "%s: option %s expects a number in %s%g, %g], got '%s'",
              a.command().c_str(), key.c_str(), lo_open ? "(" : "[", lo, hi, s.c_str());
    return v;
}
}  // namespace

double Args::number(const std::string& key, double lo, double hi) const { return number_in(*this, key, lo, hi, false); }
double Args::number(const std::string& key, double def, double lo, double hi) const {
    return has(key) ? number_in(*this, key, lo, hi, false) : def;
}
double Args::positive(const std::string& key, double def, double hi) const {
    return has(key) ? number_in(*this, key, 0, hi, true) : def;
}
std::string Args::one_of(std::initializer_list<const char*> names) const {
    std::string given, list;
    for (const char* n : names) {
        list += (list.empty() ? "" : " / ") + std::string(n);
        if (!has(n)) continue;
        LSF_CHECK(given.empty(), "%s: options %s and %s are the same option; give one", command_.c_str(),
                  given.c_str(), n);
        given = n;
    }
    return given.empty() ? *names.begin() : given;
}

Progress::Progress(std::string label, int64_t total)
    : label_(std::move(label)), total_(total), start_(std::chrono::steady_clock::now()),
      last_draw_(start_ - std::chrono::seconds(1)), tty_(isatty(fileno(stderr))) {}

void Progress::update(int64_t done, const std::string& extra) {
    auto now = std::chrono::steady_clock::now();
    if (now - last_draw_ < std::chrono::milliseconds(tty_ ? 100 : 5000)) return;
    last_draw_ = now;
    draw(done, extra, false);
}

void Progress::finish(const std::string& extra) { draw(total_, extra, true); }

void Progress::draw(int64_t done, const std::string& extra, bool final) {
    double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    double rate = secs > 0 ? double(done) / secs : 0.0;
    double eta = rate > 0 ? double(total_ - done) / rate : 0.0;
    const int width = 24;
    int fill = total_ > 0 ? int(double(width) * double(done) / double(total_)) : width;
    std::string bar(size_t(fill), '#');
    bar += std::string(size_t(width - fill), '.');
    std::fprintf(stderr, "%s%-10s [%s] %lld/%lld  %.2f it/s  %s %.0fs  %s%s", tty_ ? "\r" : "", label_.c_str(),
                 bar.c_str(), (long long)done, (long long)total_, rate, final ? "took" : "ETA",
                 final ? secs : eta, extra.c_str(), (final || !tty_) ? "\n" : "\033[K");
    std::fflush(stderr);
}

void set_threads(int n) {
    if (n <= 0) {
        if (const char* env = std::getenv("LSF_NUM_THREADS"); env && *env) {
            long long v = 0;
            LSF_CHECK(parse_int(env, &v) && v >= 1 && v <= kMaxThreads,
                      "LSF_NUM_THREADS must be an integer in [1, %d], got '%s'", kMaxThreads, env);
            n = int(v);
        }
    }
#ifdef _OPENMP
    if (n > 0) omp_set_num_threads(n);
#endif
}

void set_threads(const Args& a) { set_threads(int(a.integer("--threads", 0, 1, kMaxThreads))); }

}  // namespace lsf::app
