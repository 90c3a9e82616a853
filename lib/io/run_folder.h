// What keeps two processes (or a run and its own inputs) from overwriting each other's files:
// an exclusive lock on a folder (flock(2) on FOLDER/.lock, which holds the holder's PID), the
// clean-up of temporary files (NAME.tmp.PID, io_util.h) that a killed writer left behind, and
// file identity by device and inode (std::filesystem::equivalent) rather than by path text, so
// "out", "./out/" and a symlink to it are one folder.
#pragma once
#include <string>
#include <vector>

namespace lsf {

// Holds an exclusive advisory lock on `dir` (created if missing) for the object's lifetime; the
// kernel drops it when the process dies (kill -9 included). A second holder fails at once with an
// error naming the folder, `what` (e.g. "lsf train") and the PID of the process that holds it.
// One holder per folder: a second FolderLock on it, in this process too, fails the same way.
class FolderLock {
public:
    FolderLock(const std::string& dir, const std::string& what);
    ~FolderLock();
    FolderLock(const FolderLock&) = delete;
    FolderLock& operator=(const FolderLock&) = delete;

private:
    int fd_ = -1;  // FOLDER/.lock, flock'ed for the object's lifetime
};

// Removes dir/*.tmp.PID files whose writer is gone (PID not ours and not a live process); returns
// the paths removed. Not recursive. Live writers' files are left alone.
std::vector<std::string> remove_stale_temp_files(const std::string& dir);

// True when both paths exist and name the same file or folder (same st_dev and st_ino).
bool same_file(const std::string& a, const std::string& b);
// Throws (naming both paths and `what`) when the output `out` (file or folder) exists and is the
// input `in`. An `out` that does not exist is not `in`.
void check_not_same(const std::string& out, const std::string& in, const std::string& what);

}  // namespace lsf
