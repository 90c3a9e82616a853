// Implementation of the option parser, the command table and the progress bar (see cli.h).
#include "apps/cli.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <unistd.h>

#include "lib/core/check.h"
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

std::string Args::str(const std::string& key) const {
    auto it = values_.find(key);
    LSF_CHECK(it != values_.end(), "%s: missing required option %s", command_.c_str(), key.c_str());
    return it->second;
}
std::string Args::str(const std::string& key, const std::string& def) const {
    auto it = values_.find(key);
    return it == values_.end() ? def : it->second;
}
std::vector<std::string> Args::all(const std::string& key) const {
    std::vector<std::string> out;
    auto [b, e] = values_.equal_range(key);
    for (auto it = b; it != e; ++it) out.push_back(it->second);
    return out;
}
long long Args::integer(const std::string& key) const {
    std::string s = str(key);
    char* end = nullptr;
    long long v = std::strtoll(s.c_str(), &end, 10);
    LSF_CHECK(end && *end == 0 && !s.empty(), "%s: option %s expects an integer, got '%s'", command_.c_str(),
              key.c_str(), s.c_str());
    return v;
}
long long Args::integer(const std::string& key, long long def) const { return has(key) ? integer(key) : def; }
double Args::number(const std::string& key) const {
    std::string s = str(key);
    char* end = nullptr;
    double v = std::strtod(s.c_str(), &end);
    LSF_CHECK(end && *end == 0 && !s.empty() && std::isfinite(v), "%s: option %s expects a number, got '%s'",
              command_.c_str(), key.c_str(), s.c_str());
    return v;
}
double Args::number(const std::string& key, double def) const { return has(key) ? number(key) : def; }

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
        if (const char* env = std::getenv("LSF_NUM_THREADS")) n = std::atoi(env);
    }
#ifdef _OPENMP
    if (n > 0) omp_set_num_threads(n);
#endif
}

}  // namespace lsf::app
