// Helpers for the I/O tests: a per-test scratch folder, raw file writing, and paths of the real
// KITTI / nuScenes samples (../shared/data/real, LSF_REAL_DATA_DIR; tests skip when absent).
#pragma once
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace lsf::test {

// A fresh folder /tmp/lsf_io_<pid>_<test name>, removed when the object goes away.
struct ScratchDir {
    std::string path;
    ScratchDir() {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        path = std::filesystem::temp_directory_path().string() + "/lsf_io_" + std::to_string(getpid()) + "_" +
               info->test_suite_name() + "_" + info->name();
        std::filesystem::remove_all(path);
        std::filesystem::create_directories(path);
    }
    ~ScratchDir() { std::filesystem::remove_all(path); }
    std::string operator/(const std::string& name) const { return path + "/" + name; }
};

inline void write_raw(const std::string& path, const std::string& bytes) {
    std::filesystem::create_directories(std::filesystem::path(path).parent_path());
    std::ofstream f(path, std::ios::binary);
    f.write(bytes.data(), std::streamsize(bytes.size()));
}

inline std::string read_raw(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

inline std::string real_dir(const std::string& sub) { return std::string(LSF_REAL_DATA_DIR) + "/" + sub; }

#define LSF_REQUIRE_REAL(path)                                                                       \
    do {                                                                                             \
        if (!std::filesystem::exists(path)) GTEST_SKIP() << "real data not found at " << (path);     \
    } while (0)

// Runs f and returns the lsf::Error message ("" when nothing was thrown).
template <class F>
std::string error_of(F&& f) {
    try {
        f();
    } catch (const std::exception& e) {
        return e.what();
    }
    return "";
}

}  // namespace lsf::test
