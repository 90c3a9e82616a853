// The `lsf` command's plumbing: sub-command registry, a small option parser and a progress bar.
// Each sub-command lives in its own apps/cmd_<name>.cpp and registers itself with
//   LSF_COMMAND("check", "validate a KITTI-format dataset", run_check);
// Two-word names ("bench ops") form a family listed under `lsf bench --help`.
#pragma once
#include <chrono>
#include <cstdint>
#include <initializer_list>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace lsf::app {

// argv[0] is the (sub-)command name; options follow. Returns the process exit code.
using CommandFn = int (*)(int argc, char** argv);

struct Command {
    std::string name;     // "check" or "bench ops"
    std::string summary;  // one line for --help
    CommandFn run;
};

std::vector<Command>& command_table();

struct CommandRegistrar {
    CommandRegistrar(const char* name, const char* summary, CommandFn fn) {
        command_table().push_back({name, summary, fn});
    }
};

#define LSF_CAT2(a, b) a##b
#define LSF_CAT(a, b) LSF_CAT2(a, b)
#define LSF_COMMAND(name, summary, fn) \
    static ::lsf::app::CommandRegistrar LSF_CAT(lsf_command_, __LINE__)(name, summary, fn)

// Options of the form `--key value`, `--key=value` and bare flags `--flag`; everything
// else is positional. Unknown options are errors (throws lsf::Error naming the option).
//   Args a(argc, argv, {"--out", "--frames"}, {"--halve"});   // valued, flags
// Nothing typed is ignored: a single-valued option (str / integer / number) given twice is an
// error (only all() options repeat, e.g. --set), as is giving two spellings of one option
// (one_of). Integers parse strictly (no trailing text, no overflow) and every integer and number
// option is read with its bounds: out of range is an error naming the option and the range.
class Args {
public:
    Args(int argc, char** argv, std::set<std::string> valued, std::set<std::string> flags);

    bool has(const std::string& key) const;           // given at all (valued or flag)
    std::string str(const std::string& key) const;    // required: error when missing
    std::string str(const std::string& key, const std::string& def) const;
    std::vector<std::string> all(const std::string& key) const;  // repeatable options
    // [lo, hi] inclusive; the default is not checked (it may mean "not given", e.g. -1).
    long long integer(const std::string& key, long long lo, long long hi) const;
    long long integer(const std::string& key, long long def, long long lo, long long hi) const;
    // Finite and in [lo, hi]; positive(): in (0, hi] (e.g. a learning rate).
    double number(const std::string& key, double lo, double hi) const;
    double number(const std::string& key, double def, double lo, double hi) const;
    double positive(const std::string& key, double def, double hi) const;
    // Aliases of one option (--batch-size / --batch_size): the one given (at most one may be), else
    // the first name.
    std::string one_of(std::initializer_list<const char*> names) const;
    const std::vector<std::string>& positional() const { return positional_; }
    const std::string& command() const { return command_; }

private:
    std::string command_;
    std::multimap<std::string, std::string> values_;
    std::set<std::string> flags_given_;
    std::vector<std::string> positional_;
};

// A one-line progress bar on stderr: "simulate  [#####.....]  40/100  12.3 it/s  ETA 5s  loss 0.53".
// Redraws at most 10 times a second; prints a final line on finish(). Quiet when stderr is not a tty
// and quiet=true.
class Progress {
public:
    Progress(std::string label, int64_t total);
    void update(int64_t done, const std::string& extra = "");
    void finish(const std::string& extra = "");

private:
    void draw(int64_t done, const std::string& extra, bool final);
    std::string label_;
    int64_t total_;
    std::chrono::steady_clock::time_point start_, last_draw_;
    bool tty_;
};

// Set the OpenMP thread count from --threads N or LSF_NUM_THREADS (0 = leave the default).
void set_threads(int n);
// --threads N (1..kMaxThreads) of a command, then set_threads.
constexpr int kMaxThreads = 1024;
void set_threads(const Args& a);

}  // namespace lsf::app
