// check_kitti_dataset: a root linked to real frames is valid; each kind of broken file is
// reported as an error (or a warning for an empty box) naming the file and line / byte offset.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <limits>

#include "lib/io/kitti.h"
#include "lib/io/kitti_check.h"
#include "tests/io/io_test_util.h"

using namespace lsf;
using lsf::test::ScratchDir;
namespace fs = std::filesystem;

namespace {

struct CheckRoot {
    ScratchDir dir;
    std::string real = lsf::test::real_dir("kitti_openpcdet_pr653/training");
    bool ok = fs::exists(real);
    CheckRoot() {
        if (!ok) return;
        for (const char* sub : {"velodyne", "label_2", "calib"}) fs::create_directories(dir / ("training/" + std::string(sub)));
        for (const char* id : {"000000", "000001"}) {
            link("velodyne", id, ".bin");
            link("label_2", id, ".txt");
            link("calib", id, ".txt");
        }
    }
    void link(const std::string& sub, const std::string& id, const std::string& ext) {
        fs::create_symlink(real + "/" + sub + "/" + id + ext, path(sub, id, ext));
    }
    std::string path(const std::string& sub, const std::string& id, const std::string& ext) const {
        return dir.path + "/training/" + sub + "/" + id + ext;
    }
    // Replaces a linked file by new contents.
    void replace(const std::string& sub, const std::string& id, const std::string& ext, const std::string& bytes) {
        fs::remove(path(sub, id, ext));
        lsf::test::write_raw(path(sub, id, ext), bytes);
    }
    std::string real_text(const std::string& sub, const std::string& id, const std::string& ext) const {
        return lsf::test::read_raw(real + "/" + sub + "/" + id + ext);
    }
    KittiCheckReport run(KittiCheckOptions o = {}) const { return check_kitti_dataset(dir.path, o); }
};

// The single issue of a report (fails the test otherwise).
CheckIssue only_issue(const KittiCheckReport& r) {
    EXPECT_EQ(r.issues.size(), 1u);
    if (r.issues.size() != 1)
        for (const CheckIssue& i : r.issues) ADD_FAILURE() << "issue: " << i.str();
    return r.issues.empty() ? CheckIssue{} : r.issues[0];
}

#define REQUIRE_ROOT(c) \
    if (!(c).ok) GTEST_SKIP() << "real data not found at " << (c).real

}  // namespace

TEST(KittiCheck, RealFramesAreValid) {
    CheckRoot c;
    REQUIRE_ROOT(c);
    KittiCheckReport r = c.run();
    for (const CheckIssue& i : r.issues) ADD_FAILURE() << i.str();
    EXPECT_TRUE(r.ok());
    EXPECT_EQ(r.frames, 2);
    EXPECT_EQ(r.points, 115384 + 120268);
    EXPECT_EQ(r.objects.at("DontCare"), 4);
    EXPECT_EQ(r.objects.at("Pedestrian"), 1);
}

TEST(KittiCheck, MissingFiles) {
    CheckRoot c;
    REQUIRE_ROOT(c);
    fs::remove(c.path("label_2", "000001", ".txt"));
    CheckIssue i = only_issue(c.run());
    EXPECT_TRUE(i.error);
    EXPECT_EQ(i.file, c.path("label_2", "000001", ".txt"));
    EXPECT_EQ(i.message, "missing label file");
    fs::remove(c.path("calib", "000000", ".txt"));
    EXPECT_EQ(c.run().errors, 2);
}

TEST(KittiCheck, TruncatedEmptyAndNaNPointFiles) {
    CheckRoot c;
    REQUIRE_ROOT(c);
    std::string v = c.real_text("velodyne", "000001", ".bin");
    c.replace("velodyne", "000001", ".bin", v.substr(0, v.size() - 5));
    CheckIssue i = only_issue(c.run());
    EXPECT_EQ(i.file, c.path("velodyne", "000001", ".bin"));
    EXPECT_EQ(i.location, "byte offset " + std::to_string((v.size() - 5) / 16 * 16));
    EXPECT_NE(i.message.find("not a multiple of the point size 16"), std::string::npos);

    float nan = std::numeric_limits<float>::quiet_NaN();
    std::memcpy(&v[1000 * 16 + 8], &nan, 4);
    std::memcpy(&v[2000 * 16 + 4], &nan, 4);
    c.replace("velodyne", "000001", ".bin", v);
    i = only_issue(c.run());
    EXPECT_EQ(i.location, "byte offset 16008");
    EXPECT_EQ(i.message, "2 non-finite values (NaN/Inf), first in point 1000");

    c.replace("velodyne", "000001", ".bin", "");
    EXPECT_EQ(only_issue(c.run()).message, "empty point file");
}

TEST(KittiCheck, MalformedLabelLines) {
    CheckRoot c;
    REQUIRE_ROOT(c);
    std::string l = c.real_text("label_2", "000001", ".txt");  // 7 lines
    c.replace("label_2", "000001", ".txt", l + "Car 0.00 0 1.85 387.63 181.54\nBus 0 0 0 0 0 0 0 1 1 1 0 0 0 0\n"
                                               "Car 0 0 0 0 0 0 0 1 1 x 0 0 0 0\nCar 0 0 0 0 0 0 0 -1 1 1 0 1 10 0\n");
    KittiCheckReport r = c.run();
    ASSERT_EQ(r.errors, 4);
    std::string f = c.path("label_2", "000001", ".txt");
    EXPECT_EQ(r.issues[0].str(), "error: " + f + ": line 8: 6 fields, expected 15 (or 16 with a score)");
    EXPECT_EQ(r.issues[1].str(), "error: " + f + ": line 9: unknown class 'Bus'");
    EXPECT_EQ(r.issues[2].str(), "error: " + f + ": line 10: field 11 (l) is not a finite number: 'x'");
    EXPECT_EQ(r.issues[3].location, "line 11");
    EXPECT_NE(r.issues[3].message.find("non-positive dimensions"), std::string::npos);
}

TEST(KittiCheck, BrokenCalib) {
    CheckRoot c;
    REQUIRE_ROOT(c);
    std::string t = c.real_text("calib", "000000", ".txt");
    size_t tr = t.find("Tr_velo_to_cam:");
    c.replace("calib", "000000", ".txt", t.substr(0, tr));
    CheckIssue i = only_issue(c.run());
    EXPECT_EQ(i.file, c.path("calib", "000000", ".txt"));
    EXPECT_EQ(i.message, "missing Tr_velo_to_cam");
    std::string bad = t;
    bad.replace(t.find("7.070493000000e+02"), 18, "nan");
    c.replace("calib", "000000", ".txt", bad);
    i = only_issue(c.run());
    EXPECT_EQ(i.location, "line 1");
    EXPECT_EQ(i.message, "P0 value 1 is not a finite number: 'nan'");
}

TEST(KittiCheck, BoxWithoutPointsIsAWarningAndRingMustMatch) {
    CheckRoot c;
    REQUIRE_ROOT(c);
    std::string l = c.real_text("label_2", "000000", ".txt");
    c.replace("label_2", "000000", ".txt", l + "Car 0.00 0 0 0 0 10 10 1.5 1.6 3.9 0 1.7 400 0\n");
    KittiCheckReport r = c.run();
    EXPECT_TRUE(r.ok());
    CheckIssue i = only_issue(r);
    EXPECT_FALSE(i.error);
    EXPECT_EQ(i.str(), "warning: " + c.path("label_2", "000000", ".txt") + ": line 2: Car box contains no LiDAR points");
    KittiCheckOptions o;
    o.check_box_points = false;
    EXPECT_TRUE(c.run(o).issues.empty());

    fs::create_directories(c.dir / "training/ring");
    write_kitti_ring(c.path("ring", "000001", ".bin"), std::vector<uint8_t>(120268, 3));
    EXPECT_EQ(c.run(o).issues.size(), 0u);
    write_kitti_ring(c.path("ring", "000001", ".bin"), std::vector<uint8_t>(100, 3));
    i = only_issue(c.run(o));
    EXPECT_EQ(i.file, c.path("ring", "000001", ".bin"));
    EXPECT_EQ(i.message, "100 ring bytes but the point file has 120268 points");
}

TEST(KittiCheck, SplitFiles) {
    CheckRoot c;
    REQUIRE_ROOT(c);
    fs::create_directories(c.dir / "ImageSets");
    write_image_set(c.dir / "ImageSets/train.txt", {"000000", "000007"});
    CheckIssue i = only_issue(c.run());  // all frames checked + the split validated
    EXPECT_EQ(i.file, c.dir / "ImageSets/train.txt");
    EXPECT_NE(i.message.find("frame 000007 is listed but has no point file"), std::string::npos);
    KittiCheckOptions o;
    o.split = "train";  // only the listed frames: 000007 lacks all three files
    KittiCheckReport r = c.run(o);
    EXPECT_EQ(r.frames, 2);
    EXPECT_EQ(r.errors, 3);
    o.split = "val";
    EXPECT_EQ(only_issue(c.run(o)).message, "missing split file");
    lsf::test::write_raw(c.dir / "ImageSets/val.txt", "000000\n000000\n");
    i = only_issue(c.run(o));
    EXPECT_EQ(i.location, "line 2");
    EXPECT_EQ(i.message, "frame id 000000 listed twice");
}
