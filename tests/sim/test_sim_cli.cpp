// End-to-end tests of `lsf simulate`, `lsf downsample` and `lsf gt-database` (skipped when the
// lsf binary is not built): byte-identical datasets on 1 and 2 threads, ROOT/profile.yaml
// reproduces the dataset, unknown profile keys are errors, the shipped profiles work, and
// downsampling of simulated (ring files) and real KITTI (scan order) data.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <array>
#include <map>
#include <unistd.h>
#include <sstream>

#include "lib/io/io_util.h"
#include "lib/io/kitti.h"
#include "tests/cli_util.h"

namespace fs = std::filesystem;

namespace {
const std::string kBin = LSF_BIN, kSrc = LSF_SOURCE_DIR, kReal = LSF_REAL_DATA_DIR;

using lsf::test::CmdResult;
using lsf::test::run_lsf;

std::string tmp_dir(const std::string& name) {
    std::string d = fs::temp_directory_path() / ("lsf_simcli_" + std::to_string(::getpid()) + "_" + name);
    fs::remove_all(d);
    return d;
}

// Every regular file under a, relative path -> bytes; equal trees have equal maps.
std::map<std::string, std::vector<uint8_t>> tree(const std::string& a) {
    std::map<std::string, std::vector<uint8_t>> m;
    for (const auto& e : fs::recursive_directory_iterator(a))
        if (e.is_regular_file()) m[fs::relative(e.path(), a).string()] = lsf::read_file_bytes(e.path().string());
    return m;
}

#define REQUIRE_LSF() \
    if (!fs::exists(kBin)) GTEST_SKIP() << "lsf binary not built at " << kBin
}  // namespace

TEST(SimulateCli, SameBytesOnOneAndTwoThreadsAndFromTheSavedProfile) {
    REQUIRE_LSF();
    std::string a = tmp_dir("a"), b = tmp_dir("b"), c = tmp_dir("c");
    std::string prof = kSrc + "/data/sensors/kitti-like.yaml";
    CmdResult ra =
        run_lsf("simulate --profile " + prof + " --frames 3 --val-frames 2 --seed 5 --out " + a + " --threads 1");
    ASSERT_EQ(ra.code, 0) << ra.out;
    CmdResult rb =
        run_lsf("simulate --profile " + prof + " --frames 3 --val-frames 2 --seed 5 --out " + b + " --threads 2");
    ASSERT_EQ(rb.code, 0) << rb.out;
    auto ta = tree(a);
    EXPECT_EQ(ta.size(), 5 * 5 + 3u);  // 5 files per frame, 2 ImageSets, profile.yaml
    EXPECT_TRUE(ta == tree(b)) << "thread count changed the dataset";
    CmdResult rc = run_lsf("simulate --profile " + a + "/profile.yaml --frames 3 --val-frames 2 --seed 5 --out " + c);
    ASSERT_EQ(rc.code, 0) << rc.out;
    EXPECT_TRUE(ta == tree(c)) << "ROOT/profile.yaml does not reproduce the dataset";
    EXPECT_EQ(lsf::read_image_set(a + "/ImageSets/train.txt"),
              (std::vector<std::string>{"000000", "000001", "000002"}));
    EXPECT_EQ(lsf::read_image_set(a + "/ImageSets/val.txt"), (std::vector<std::string>{"000003", "000004"}));
    for (const std::string& d : {a, b, c}) fs::remove_all(d);
}

TEST(SimulateCli, ShippedProfilesWriteConsistentFrames) {
    REQUIRE_LSF();
    for (const char* name : {"waymo-like", "kitti-like", "nuscenes-like"}) {
        std::string d = tmp_dir(name);
        CmdResult r = run_lsf(std::string("simulate --profile ") + name + " --frames 1 --seed 1 --out " + d);
        ASSERT_EQ(r.code, 0) << r.out;
        lsf::PointCloud pc = lsf::read_kitti_velodyne(d + "/training/velodyne/000000.bin");
        std::vector<uint8_t> ring = lsf::read_kitti_ring(d + "/training/ring/000000.bin", pc.size());
        int beams = std::string(name) == "nuscenes-like" ? 32 : 64;
        int mx = 0;
        for (uint8_t v : ring) mx = std::max(mx, int(v));
        EXPECT_EQ(mx, beams - 1) << name;
        EXPECT_GT(pc.size(), beams * 500) << name;
        EXPECT_FALSE(lsf::read_kitti_label(d + "/training/label_2/000000.txt").empty()) << name;
        lsf::read_kitti_calib(d + "/training/calib/000000.txt");
        fs::remove_all(d);
    }
}

// FNV-1a 64 of a file's bytes.
uint64_t fnv1a(const std::string& path) {
    uint64_t h = 0xcbf29ce484222325ull;
    for (uint8_t c : lsf::read_file_bytes(path)) h = (h ^ c) * 0x100000001b3ull;
    return h;
}

// The shipped profiles produce the bytes they produced before the urban scene model and the
// parametric vehicles existed (pinned hashes of frame 000002, seed 5): the new models are
// selected by profile keys and the default generator is unchanged.
TEST(SimulateCli, ShippedProfilesKeepTheirBytes) {
    REQUIRE_LSF();
    const std::map<std::string, std::array<uint64_t, 3>> pinned = {
        {"kitti-like", {0x792d33d94bb35283ull, 0x6f2f11ed473e082eull, 0x1291c38f010c7e7dull}},
        {"waymo-like", {0x87822c7bbb705bb9ull, 0x5f3169903c1c35e5ull, 0x552f45870c484006ull}},
        {"nuscenes-like", {0x714df17ade2d8180ull, 0x6f45246dbba5c0a9ull, 0x151772c54ebe120dull}}};
    for (const auto& [name, h] : pinned) {
        std::string d = tmp_dir("pin_" + name);
        CmdResult r = run_lsf("simulate --profile " + name + " --frames 3 --seed 5 --out " + d + " --threads 2");
        ASSERT_EQ(r.code, 0) << r.out;
        EXPECT_EQ(fnv1a(d + "/training/velodyne/000002.bin"), h[0]) << name;
        EXPECT_EQ(fnv1a(d + "/training/label_2/000002.txt"), h[1]) << name;
        EXPECT_EQ(fnv1a(d + "/training/ring/000002.bin"), h[2]) << name;
        EXPECT_EQ(lsf::read_file_text(d + "/profile.yaml").find("model:"), std::string::npos) << name;
        fs::remove_all(d);
    }
}

// The urban domains: 1 and 2 threads give the same bytes, ROOT/profile.yaml (which now carries
// the model keys) reproduces the dataset, and sim-stats reads it.
TEST(SimulateCli, UrbanProfilesAreReproducible) {
    REQUIRE_LSF();
    for (const char* name : {"kitti-like-urban", "waymo-like-urban", "nuscenes-like-urban"}) {
        std::string a = tmp_dir(std::string(name) + "a"), b = tmp_dir(std::string(name) + "b"),
                    c = tmp_dir(std::string(name) + "c");
        CmdResult ra = run_lsf(std::string("simulate --profile ") + name + " --frames 2 --seed 3 --out " + a +
                               " --threads 1");
        ASSERT_EQ(ra.code, 0) << ra.out;
        CmdResult rb = run_lsf(std::string("simulate --profile ") + name + " --frames 2 --seed 3 --out " + b +
                               " --threads 2");
        ASSERT_EQ(rb.code, 0) << rb.out;
        auto ta = tree(a);
        EXPECT_TRUE(ta == tree(b)) << name << ": thread count changed the dataset";
        EXPECT_NE(lsf::read_file_text(a + "/profile.yaml").find("model: urban"), std::string::npos);
        for (const char* id : {"000000", "000001"}) {  // every beam returns points (ego roof shadow)
            std::vector<uint8_t> ring = lsf::read_kitti_ring(a + "/training/ring/" + id + ".bin");
            std::vector<int> per(64, 0);
            for (uint8_t v : ring) ++per[v];
            int beams = std::string(name) == "nuscenes-like-urban" ? 32 : 64;
            for (int b = 0; b < beams; ++b) EXPECT_GT(per[size_t(b)], 50) << name << " frame " << id << " beam " << b;
        }
        CmdResult rc = run_lsf("simulate --profile " + a + "/profile.yaml --frames 2 --seed 3 --out " + c);
        ASSERT_EQ(rc.code, 0) << rc.out;
        EXPECT_TRUE(ta == tree(c)) << name << ": ROOT/profile.yaml does not reproduce the dataset";
        CmdResult rs = run_lsf("sim-stats --root " + a);
        ASSERT_EQ(rs.code, 0) << rs.out;
        EXPECT_NE(rs.out.find("frames 2,"), std::string::npos) << rs.out;
        for (const std::string& d : {a, b, c}) fs::remove_all(d);
    }
}

TEST(SimulateCli, UnknownProfileKeysAreErrorsWithTheLine) {
    REQUIRE_LSF();
    std::string d = tmp_dir("bad");
    fs::create_directories(d);
    std::ofstream(d + "/p.yaml")
        << "sensor:\n  beams: 40\n  elevation_deg: {min: -20, max: 5}\n  point_per_beam: 900\n";
    CmdResult r = run_lsf("simulate --profile " + d + "/p.yaml --frames 1 --seed 1 --out " + d + "/out");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.out.find("p.yaml:4"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("unknown key 'point_per_beam'"), std::string::npos) << r.out;
    // A user's own 40-beam sensor works.
    std::ofstream(d + "/p.yaml")
        << "sensor:\n  beams: 40\n  elevation_deg: {min: -20, max: 5}\n  points_per_beam: 900\n"
        << "scene:\n  classes:\n    Car: {count: [2, 4]}\n";
    r = run_lsf("simulate --profile " + d + "/p.yaml --frames 1 --seed 1 --out " + d + "/out");
    ASSERT_EQ(r.code, 0) << r.out;
    std::vector<uint8_t> ring = lsf::read_kitti_ring(d + "/out/training/ring/000000.bin");
    EXPECT_EQ(*std::max_element(ring.begin(), ring.end()), 39);
    std::ofstream(d + "/p.yaml") << "sensor:\n  beams: 40\n  dropout: 1.5\n";
    r = run_lsf("simulate --profile " + d + "/p.yaml --frames 1 --seed 1 --out " + d + "/out");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.out.find("dropout"), std::string::npos) << r.out;
    fs::remove_all(d);
}

TEST(DownsampleCli, SimulatedAndRealKittiData) {
    REQUIRE_LSF();
    std::string a = tmp_dir("ds_in"), b = tmp_dir("ds_out");
    ASSERT_EQ(run_lsf("simulate --profile kitti-like --frames 2 --seed 3 --out " + a).code, 0);
    CmdResult r = run_lsf("downsample --in " + a + " --beams 16 --halve --out " + b);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("beams found 64 (ring), beams kept 16"), std::string::npos) << r.out;
    for (const char* id : {"000000", "000001"}) {
        std::string s = id;
        lsf::PointCloud in = lsf::read_kitti_velodyne(a + "/training/velodyne/" + s + ".bin");
        lsf::PointCloud out = lsf::read_kitti_velodyne(b + "/training/velodyne/" + s + ".bin");
        EXPECT_NEAR(double(out.size()) / double(in.size()), 0.125, 0.03);
        std::vector<uint8_t> ring = lsf::read_kitti_ring(b + "/training/ring/" + s + ".bin", out.size());
        EXPECT_EQ(*std::max_element(ring.begin(), ring.end()), 15);
        EXPECT_EQ(lsf::read_file_text(a + "/training/label_2/" + s + ".txt"),
                  lsf::read_file_text(b + "/training/label_2/" + s + ".txt"));
    }
    EXPECT_EQ(lsf::read_image_set(b + "/ImageSets/train.txt").size(), 2u);
    CmdResult g = run_lsf("gt-database " + a);
    EXPECT_EQ(g.code, 0) << g.out;
    EXPECT_TRUE(fs::exists(a + "/lsf_gt_database_train.bin"));
    fs::remove_all(a);
    fs::remove_all(b);
    if (!fs::exists(kReal + "/kitti_openpcdet_pr653")) GTEST_SKIP() << "real data not found at " << kReal;
    r = run_lsf("downsample --in " + kReal + "/kitti_openpcdet_pr653 --beams 32 --method scan --out " + b);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("6 frames, beams found 64 (scan), beams kept 32"), std::string::npos) << r.out;
    r = run_lsf("downsample --in " + kReal +
            "/kitti_pointpillars_demo --velodyne-dir velodyne_reduced --beams 32 "
            "--method scan --out " +
            b + "_r");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.out.find("does not apply"), std::string::npos) << r.out;
    fs::remove_all(b);
    fs::remove_all(b + "_r");
}
