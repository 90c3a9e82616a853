// Shared helper of the command-line tests (tests/apps, tests/sim: the folders whose tests depend on
// the `lsf` target, LSF_BIN): run `lsf ARGS` in a shell and collect its exit code and output.
#pragma once
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <string>

namespace lsf::test {

struct CmdResult {
    int code = -1;    // exit status; -1 when the shell could not start or the process was killed
    std::string out;  // stdout + stderr
};

// Passive OpenMP waiting unless the environment sets a policy: on a machine shared with other jobs,
// spinning worker threads make each small parallel region wait for descheduled spinners (30x
// slower measured under load).
inline CmdResult run_lsf(const std::string& args) {
    CmdResult r;
    const char* wp = std::getenv("OMP_WAIT_POLICY");
    const std::string cmd = std::string(wp ? "" : "OMP_WAIT_POLICY=passive ") + LSF_BIN + " " + args + " 2>&1";
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) return r;
    char buf[4096];
    size_t n;
    while ((n = fread(buf, 1, sizeof(buf), p)) > 0) r.out.append(buf, n);
    const int st = pclose(p);
    r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    return r;
}

}  // namespace lsf::test
