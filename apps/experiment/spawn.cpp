// posix_spawn runner (spawn.h): a pipe carries the child's stdout and stderr; the parent copies every
// chunk to its stdout and to the log file as it arrives, so progress is visible and kept.
#include "apps/experiment/spawn.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "lib/core/check.h"

extern char** environ;

namespace lsf::exp {

std::string self_exe() {
    char buf[4096];
    const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof(buf) - 1);
    LSF_CHECK(n > 0, "experiment: cannot read /proc/self/exe: %s", std::strerror(errno));
    return std::string(buf, size_t(n));
}

int spawn_and_wait(const Command& c) {
    LSF_CHECK(!c.argv.empty(), "experiment: empty command");
    FILE* log = std::fopen(c.log.c_str(), "a");
    LSF_CHECK(log, "experiment: cannot open log file %s: %s", c.log.c_str(), std::strerror(errno));
    std::fprintf(log, "$ %s\n", command_text(c).c_str());
    std::fflush(log);
    int fds[2];
    LSF_CHECK(::pipe2(fds, O_CLOEXEC) == 0, "experiment: pipe: %s", std::strerror(errno));
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, fds[1], 1);
    posix_spawn_file_actions_adddup2(&fa, fds[1], 2);
    std::vector<char*> argv;
    for (const std::string& a : c.argv)
        argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    std::fflush(stdout);
    pid_t pid = 0;
    const int err = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    ::close(fds[1]);
    if (err != 0) {
        ::close(fds[0]);
        std::fclose(log);
        LSF_FAIL("experiment: cannot start %s: %s", argv[0], std::strerror(err));
    }
    char buf[8192];
    for (;;) {
        const ssize_t n = ::read(fds[0], buf, sizeof buf);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) break;
        std::fwrite(buf, 1, size_t(n), stdout);
        std::fflush(stdout);
        std::fwrite(buf, 1, size_t(n), log);
        std::fflush(log);
    }
    ::close(fds[0]);
    int st = 0;
    while (::waitpid(pid, &st, 0) < 0 && errno == EINTR) {
    }
    const int code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
    std::fprintf(log, "# exit code %d\n", code);
    std::fclose(log);
    return code;
}

}  // namespace lsf::exp
