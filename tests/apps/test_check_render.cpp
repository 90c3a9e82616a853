// CLI tests of `lsf check` and `lsf render`: run the built binary (LSF_BIN) on the real frames
// and on broken copies, and look at the pictures it writes (PNG header, PPM pixels).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "tests/cli_util.h"

namespace fs = std::filesystem;

namespace {

using lsf::test::CmdResult;
using lsf::test::run_lsf;

std::string real(const std::string& sub) { return std::string(LSF_REAL_DATA_DIR) + "/" + sub; }

struct Tmp {
    std::string path;
    Tmp() {
        const auto* t = ::testing::UnitTest::GetInstance()->current_test_info();
        path = fs::temp_directory_path().string() + "/lsf_cli_" + std::to_string(getpid()) + "_" + t->name();
        fs::remove_all(path);
        fs::create_directories(path);
    }
    ~Tmp() { fs::remove_all(path); }
    std::string operator/(const std::string& n) const { return path + "/" + n; }
};

void write_file(const std::string& path, const std::string& bytes) {
    fs::create_directories(fs::path(path).parent_path());
    std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
}
std::string read_file(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

struct Ppm {
    int w = 0, h = 0;
    std::string rgb;
    std::array<int, 3> at(int c, int r) const {
        size_t i = (size_t(r) * size_t(w) + size_t(c)) * 3;
        return {uint8_t(rgb[i]), uint8_t(rgb[i + 1]), uint8_t(rgb[i + 2])};
    }
};
Ppm read_ppm(const std::string& path) {
    std::string s = read_file(path);
    Ppm p;
    int off = 0;
    if (std::sscanf(s.c_str(), "P6\n%d %d\n255\n%n", &p.w, &p.h, &off) != 2 || off == 0) return p;
    p.rgb = s.substr(size_t(off));
    return p;
}

#define REQUIRE_REAL(p) \
    if (!fs::exists(p)) GTEST_SKIP() << "real data not found at " << (p)

const std::array<int, 3> kBackground = {16, 16, 16};

}  // namespace

TEST(CliCheck, RealRootsAreValid) {
    std::string root = real("kitti_openpcdet_pr653");
    REQUIRE_REAL(root);
    CmdResult r = run_lsf("check " + root);
    EXPECT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("6 frames, 716715 points, objects: Car 5 Cyclist 1 DontCare 15 Misc 1 Pedestrian 2 Truck 1"),
              std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("0 errors, 0 warnings -> OK"), std::string::npos) << r.out;
    r = run_lsf("check " + real("kitti_pointpillars_demo") + " --velodyne-dir velodyne_reduced");
    EXPECT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("1 frames, 19097 points"), std::string::npos) << r.out;
}

TEST(CliCheck, RejectsEachBrokenFileAndNamesIt) {
    std::string src = real("kitti_openpcdet_pr653/training");
    REQUIRE_REAL(src);
    Tmp t;
    const std::vector<std::string> ids = {"000000", "000001", "000002", "000003", "000004"};
    for (const std::string& id : ids) {
        write_file(t / ("training/velodyne/" + id + ".bin"), read_file(src + "/velodyne/" + id + ".bin"));
        write_file(t / ("training/label_2/" + id + ".txt"), read_file(src + "/label_2/" + id + ".txt"));
        write_file(t / ("training/calib/" + id + ".txt"), read_file(src + "/calib/" + id + ".txt"));
    }
    EXPECT_EQ(run_lsf("check " + t.path).code, 0);
    // 000000: truncated points; 000001: NaN point; 000002: bad label line; 000003: NaN calib; 000004: no calib.
    std::string v0 = read_file(src + "/velodyne/000000.bin");
    write_file(t / "training/velodyne/000000.bin", v0.substr(0, v0.size() - 7));
    std::string v1 = read_file(src + "/velodyne/000001.bin");
    float nan = std::numeric_limits<float>::quiet_NaN();
    std::memcpy(&v1[16 * 5 + 4], &nan, 4);
    write_file(t / "training/velodyne/000001.bin", v1);
    write_file(t / "training/label_2/000002.txt", read_file(src + "/label_2/000002.txt") + "Car 0 0 1.5 1 2 3\n");
    std::string c3 = read_file(src + "/calib/000003.txt");
    c3.replace(c3.find("R0_rect: ") + 9, 18, "inf");
    write_file(t / "training/calib/000003.txt", c3);
    fs::remove(t / "training/calib/000004.txt");

    CmdResult r = run_lsf("check " + t.path);
    EXPECT_EQ(r.code, 1) << r.out;
    const std::vector<std::string> expect = {
        "error: " + t.path + "/training/velodyne/000000.bin: byte offset " + std::to_string((v0.size() - 7) / 16 * 16) +
            ": size " + std::to_string(v0.size() - 7) + " bytes is not a multiple of the point size 16",
        "error: " + t.path + "/training/velodyne/000001.bin: byte offset 84: 1 non-finite values (NaN/Inf), first in "
                             "point 5",
        "error: " + t.path + "/training/label_2/000002.txt: line 3: 7 fields, expected 15",
        "error: " + t.path + "/training/calib/000003.txt: line 5: R0_rect value 1 is not a finite number: 'inf'",
        "error: " + t.path + "/training/calib/000004.txt: missing calib file",
        "5 errors, 0 warnings -> INVALID"};
    for (const std::string& e : expect) EXPECT_NE(r.out.find(e), std::string::npos) << "missing: " << e << "\n" << r.out;

    CmdResult none = run_lsf("check " + t / "nowhere");
    EXPECT_EQ(none.code, 1);
    EXPECT_NE(none.out.find("nowhere/training: not a directory"), std::string::npos) << none.out;
    EXPECT_EQ(run_lsf("check").code, 2);  // usage error
}

TEST(CliRender, RealFramePngHasTheRangeSize) {
    std::string src = real("kitti_openpcdet_pr653/training");
    REQUIRE_REAL(src);
    Tmp t;
    CmdResult r = run_lsf("render --points " + src + "/velodyne/000001.bin --labels " + src + "/label_2/000001.txt --calib " +
                src + "/calib/000001.txt --range -40,-30,60,30 --resolution 0.125 --out " + t / "bev.png");
    ASSERT_EQ(r.code, 0) << r.out;
    std::string png = read_file(t / "bev.png");
    ASSERT_GT(png.size(), 33u);
    EXPECT_EQ(png.substr(1, 3), "PNG");
    auto be32 = [&](size_t o) {
        return (uint32_t(uint8_t(png[o])) << 24) | (uint32_t(uint8_t(png[o + 1])) << 16) |
               (uint32_t(uint8_t(png[o + 2])) << 8) | uint32_t(uint8_t(png[o + 3]));
    };
    EXPECT_EQ(be32(16), 480u);  // width = 60 m / 0.125
    EXPECT_EQ(be32(20), 800u);  // height = 100 m / 0.125
    EXPECT_NE(r.out.find("480 x 800 pixels, 120268 points, 3 ground-truth boxes"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(t / ("bev.png.tmp." + std::to_string(getpid()))));

    // The same picture as PPM: many non-background pixels where the 120k points fall.
    ASSERT_EQ(run_lsf("render --points " + src + "/velodyne/000001.bin --range -40,-30,60,30 --resolution 0.125 --grid 0 "
                  "--out " + t / "bev.ppm").code, 0);
    Ppm p = read_ppm(t / "bev.ppm");
    ASSERT_EQ(p.w, 480);
    ASSERT_EQ(p.h, 800);
    int lit = 0;
    for (int r2 = 0; r2 < p.h; ++r2)
        for (int c = 0; c < p.w; ++c) lit += p.at(c, r2) != kBackground;
    EXPECT_GT(lit, 20000);
}

TEST(CliRender, PointsBoxesAndScoresLandOnTheExpectedPixels) {
    std::string src = real("kitti_openpcdet_pr653/training");
    REQUIRE_REAL(src);
    Tmp t;
    // Three points; default range x 0..70.4, y -40..40, 0.1 m/pixel: col = (40 - y) * 10, row = (70.4 - x) * 10.
    std::vector<float> pts = {20.05f, 5.05f, -1.f, 0.5f,   // z -1 -> t 0.5 -> pure green
                              50.05f, -10.05f, 1.f, 0.5f,  // z 1 -> red
                              30.05f, 30.05f, -3.f, 0.5f}; // z -3 -> blue
    write_file(t / "p.bin", std::string(reinterpret_cast<const char*>(pts.data()), pts.size() * 4));
    ASSERT_EQ(run_lsf("render --points " + t / "p.bin --grid 0 --out " + t / "p.ppm").code, 0);
    Ppm p = read_ppm(t / "p.ppm");
    ASSERT_EQ(p.w, 800);
    ASSERT_EQ(p.h, 704);
    EXPECT_EQ(p.at(349, 503), (std::array<int, 3>{0, 255, 0}));
    EXPECT_EQ(p.at(500, 203), (std::array<int, 3>{255, 0, 0}));
    EXPECT_EQ(p.at(99, 403), (std::array<int, 3>{0, 0, 255}));
    int lit = 0;  // outside the scale bar (bottom-left) only the three points are drawn
    for (int r = 0; r < p.h - 30; ++r)
        for (int c = 0; c < p.w; ++c) lit += p.at(c, r) != kBackground;
    EXPECT_EQ(lit, 3);
    int bar = 0;
    for (int r = p.h - 30; r < p.h; ++r)
        for (int c = 0; c < 200; ++c) bar += p.at(c, r) == std::array<int, 3>{255, 255, 255};
    EXPECT_GT(bar, 300);  // 10 m bar = 100 px x 3 rows + ticks + "10m"

    // A ground-truth Car (green) and the same box as a detection with a score (red + digits).
    std::string calib = src + "/calib/000001.txt";
    std::string car = "Car 0.00 0 1.85 387.63 181.54 423.81 203.12 1.67 1.87 3.69 -16.53 2.39 58.49 1.57";
    write_file(t / "gt.txt", car + "\n");
    write_file(t / "det.txt", car + " 0.87\n");
    CmdResult r = run_lsf("render --points " + t / "p.bin --grid 0 --labels " + t / "gt.txt --results " + t / "det.txt --calib " +
                calib + " --out " + t / "b.ppm");
    ASSERT_EQ(r.code, 0) << r.out;
    Ppm b = read_ppm(t / "b.ppm");
    int green = 0, red = 0;
    for (int rr = 0; rr < b.h; ++rr)
        for (int c = 0; c < b.w; ++c) {
            green += b.at(c, rr) == std::array<int, 3>{40, 230, 60};
            red += b.at(c, rr) == std::array<int, 3>{255, 60, 60};
        }
    EXPECT_EQ(green, 0);  // the detection is drawn over the identical ground-truth box
    EXPECT_GT(red, 2 * 2 * (37 + 19));  // outline (2-px pen) + heading tick + "0.87"
    // Without the detection the outline is green, and the red digit pixels are gone.
    ASSERT_EQ(run_lsf("render --points " + t / "p.bin --grid 0 --labels " + t / "gt.txt --calib " + calib + " --out " +
                  t / "g.ppm").code, 0);
    Ppm g = read_ppm(t / "g.ppm");
    int green_only = 0, red_only = 0;
    for (int rr = 0; rr < g.h; ++rr)
        for (int c = 0; c < g.w; ++c) {
            green_only += g.at(c, rr) == std::array<int, 3>{40, 230, 60};
            red_only += g.at(c, rr) == std::array<int, 3>{255, 60, 60};
        }
    EXPECT_EQ(red_only, 0);
    EXPECT_GT(green_only, 2 * 2 * (37 + 19));
    EXPECT_GT(red, green_only);  // the score digits add red pixels beyond the outline

    // --results twice: two panels 8 px apart, each exactly the single-results picture of its file
    // (an empty result file = ground truth only).
    write_file(t / "none.txt", "");
    r = run_lsf("render --points " + t / "p.bin --grid 0 --labels " + t / "gt.txt --results " + t / "det.txt --results " +
                t / "none.txt --calib " + calib + " --out " + t / "two.ppm");
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("in 2 panel(s)"), std::string::npos) << r.out;
    Ppm two = read_ppm(t / "two.ppm");
    ASSERT_EQ(two.w, 2 * b.w + 8);
    ASSERT_EQ(two.h, b.h);
    int diff_left = 0, diff_right = 0, gap = 0;
    for (int rr = 0; rr < b.h; ++rr) {
        for (int c = 0; c < b.w; ++c) {
            diff_left += two.at(c, rr) != b.at(c, rr);
            diff_right += two.at(b.w + 8 + c, rr) != g.at(c, rr);
        }
        for (int c = b.w; c < b.w + 8; ++c) gap += two.at(c, rr) != kBackground;
    }
    EXPECT_EQ(diff_left, 0);
    EXPECT_EQ(diff_right, 0);
    EXPECT_EQ(gap, 0);
}

TEST(CliRender, BadInputIsAnErrorNamingTheFile) {
    Tmp t;
    write_file(t / "trunc.bin", std::string(16 * 4 + 3, '\0'));
    CmdResult r = run_lsf("render --points " + t / "trunc.bin --out " + t / "x.png");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.out.find("trunc.bin: size 67 bytes is not a multiple of the point size 16"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(t / "x.png"));
    write_file(t / "ok.bin", std::string(16 * 4, '\0'));
    write_file(t / "l.txt", "Car 0 0 0\n");
    r = run_lsf("render --points " + t / "ok.bin --labels " + t / "l.txt --out " + t / "x.png");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.out.find("--labels / --results need --calib"), std::string::npos) << r.out;
    r = run_lsf("render --points " + t / "ok.bin --out " + t / "x.jpg");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.out.find("unknown picture format"), std::string::npos) << r.out;
    r = run_lsf("render --points " + t / "ok.bin --format pcd --out " + t / "x.png");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.out.find("ok.bin:1: unknown PCD header keyword"), std::string::npos) << r.out;
}
