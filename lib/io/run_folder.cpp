// FolderLock, stale temporary files and file identity (see run_folder.h). The lock follows the
// usual flock(2) pid-file pattern: open FOLDER/.lock, flock(LOCK_EX | LOCK_NB), write our PID.
#include "lib/io/run_folder.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "lib/core/check.h"
#include "lib/io/io_util.h"

namespace lsf {
namespace fs = std::filesystem;

FolderLock::FolderLock(const std::string& dir, const std::string& what) {
    fs::create_directories(dir);
    const std::string path = fs::canonical(dir).string() + "/.lock";
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) LSF_FAIL("%s: cannot open the lock file %s (%s)", what.c_str(), path.c_str(), std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
        const int e = errno;
        char buf[32] = {0};
        const ssize_t n = ::pread(fd_, buf, sizeof buf - 1, 0);
        ::close(fd_);
        std::string pid = n > 0 ? std::string(buf, size_t(n)) : "";
        while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
        if (e == EWOULDBLOCK)
            LSF_FAIL("%s: %s is in use by another process (PID %s holds %s); wait for it to finish or use "
                     "another folder", what.c_str(), dir.c_str(), pid.empty() ? "?" : pid.c_str(), path.c_str());
        LSF_FAIL("%s: cannot lock %s (%s)", what.c_str(), path.c_str(), std::strerror(e));
    }
    const std::string me = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, me.data(), me.size(), 0) != ssize_t(me.size())) {
        // The lock holds without the PID text; only the error message of a second process loses it.
    }
}

// Closing releases the flock; the file stays (removing it would race a new holder).
FolderLock::~FolderLock() { ::close(fd_); }

std::vector<std::string> remove_stale_temp_files(const std::string& dir) {
    std::vector<std::string> removed;
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return removed;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
        const std::string name = e.path().filename().string();
        const size_t pos = name.rfind(".tmp.");
        if (pos == std::string::npos || pos == 0) continue;
        const std::string digits = name.substr(pos + 5);
        long long pid = 0;
        if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos || !parse_int(digits, &pid))
            continue;
        if (pid == ::getpid()) continue;
        if (pid > 0 && pid <= 0x7fffffff && (::kill(pid_t(pid), 0) == 0 || errno == EPERM)) continue;  // alive
        if (fs::remove(e.path(), ec)) removed.push_back(e.path().string());
    }
    return removed;
}

bool same_file(const std::string& a, const std::string& b) {
    std::error_code ec;
    const bool eq = fs::equivalent(a, b, ec);
    return !ec && eq;
}

void check_not_same(const std::string& out, const std::string& in, const std::string& what) {
    LSF_CHECK(!same_file(out, in), "%s: the output %s is the input %s (the same file or folder); choose another output",
              what.c_str(), out.c_str(), in.c_str());
}

}  // namespace lsf
