// Absurd but finite input values and bad geometry in lib/io: the plausible-value limits of
// point_limits.h (real KITTI / nuScenes frames pass; one intensity 1e30 is found with its point
// index; error / clip / drop), `check_kitti_dataset` reporting such a point and a singular
// calibration with the file and going on with the other frames, the calibration reader refusing a
// singular matrix, KittiDataset applying the policy, and a directory given as a file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>

#include "lib/core/check.h"
#include "lib/io/io_util.h"
#include "lib/io/kitti.h"
#include "lib/io/kitti_check.h"
#include "lib/io/kitti_dataset.h"
#include "lib/io/point_limits.h"
#include "tests/io/io_test_util.h"

using namespace lsf;
using lsf::test::error_of;
using lsf::test::ScratchDir;
namespace fs = std::filesystem;

namespace {

PointCloud grid_cloud(int n) {  // n points on a line, intensity 0.5, with rings
    PointCloud pc;
    pc.data.resize(size_t(n) * 4);
    for (int i = 0; i < n; ++i) {
        float* p = pc.point(i);
        p[0] = float(i), p[1] = 1.f, p[2] = -1.f, p[3] = 0.5f;
        pc.ring.push_back(uint8_t(i));
    }
    return pc;
}

// A KITTI root of `frames` simulated-looking frames: 40 points, one box, a valid calibration.
std::string make_root(const ScratchDir& d, int frames) {
    Calib c;
    c.P2 = {721.5, 0, 609.6, 44.9, 0, 721.5, 172.9, 0.2, 0, 0, 1, 0.003};
    c.R0_rect = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    c.Tr_velo_to_cam = {0, -1, 0, 0, 0, 0, -1, 0, 1, 0, 0, 0};
    for (const char* sub : {"velodyne", "label_2", "calib"}) fs::create_directories(d / ("training/" + std::string(sub)));
    for (int i = 0; i < frames; ++i) {
        const std::string id = kitti_frame_id(i);
        PointCloud pc = grid_cloud(40);
        for (int k = 0; k < 40; ++k) pc.point(k)[0] = 10.f + 0.05f * float(k), pc.point(k)[1] = 0.f, pc.point(k)[2] = -0.5f;
        pc.ring.clear();
        write_kitti_velodyne(d / ("training/velodyne/" + id + ".bin"), pc);
        write_kitti_calib(d / ("training/calib/" + id + ".txt"), c);
        std::ofstream(d / ("training/label_2/" + id + ".txt"))
            << "Car 0.00 0 0.0 100 100 200 200 1.5 1.6 3.9 0.0 1.0 11.0 0.0\n";
    }
    return d.path;
}

}  // namespace

TEST(PointLimits, RealFramesPassTheDefaults) {
    const PointLimits lim;
    int checked = 0;
    const std::string kitti = lsf::test::real_dir("kitti_openpcdet_pr653/training/velodyne");
    if (fs::exists(kitti))
        for (const auto& e : fs::directory_iterator(kitti)) {
            const LimitViolations v = find_out_of_limits(read_kitti_velodyne(e.path().string()), lim);
            EXPECT_FALSE(v.any()) << e.path() << ": " << v.str(lim);
            ++checked;
        }
    const std::string nus = lsf::test::real_dir("nuscenes_mmdet3d_demo/samples/LIDAR_TOP");
    if (fs::exists(nus))
        for (const auto& e : fs::directory_iterator(nus)) {
            const PointCloud pc = read_nuscenes_bin(e.path().string());
            const LimitViolations v = find_out_of_limits(pc, lim);
            EXPECT_FALSE(v.any()) << e.path() << ": " << v.str(lim);
            float imax = 0;
            for (int64_t i = 0; i < pc.size(); ++i) imax = std::max(imax, pc.point(i)[3]);
            EXPECT_GT(imax, 1.f);  // nuScenes stores 0..255: the range must not assume KITTI's [0, 1]
            ++checked;
        }
    if (checked == 0) GTEST_SKIP() << "real data not found";
    EXPECT_GE(checked, 7);
}

TEST(PointLimits, AbsurdIntensityIsFoundWithItsPointIndex) {
    PointCloud pc = grid_cloud(40);
    pc.point(17)[3] = 1e30f;
    pc.point(30)[1] = -5000.f;
    const PointLimits lim;
    const LimitViolations v = find_out_of_limits(pc, lim);
    EXPECT_EQ(v.points, 2);
    EXPECT_EQ(v.first_point, 17);
    EXPECT_EQ(v.first_column, 3);
    EXPECT_EQ(v.first_value, double(1e30f));
    EXPECT_EQ(v.str(lim), "point 17: intensity (column 3) 1e+30 outside the plausible range [0, 1e+06] (2 points in all)");
    PointLimits no_intensity;
    no_intensity.intensity_column = -1;
    EXPECT_EQ(find_out_of_limits(pc, no_intensity).first_point, 30);
    PointCloud nan_pc = grid_cloud(3);
    nan_pc.point(2)[2] = std::nanf("");
    EXPECT_EQ(find_out_of_limits(nan_pc, lim).first_point, 2);  // NaN is outside too
}

TEST(PointLimits, ErrorClipAndDropPolicies) {
    PointCloud base = grid_cloud(40);
    base.point(17)[3] = 1e30f;
    base.point(30)[1] = -5000.f;
    const PointLimits lim;
    PointCloud e = base;
    const std::string msg = error_of([&] { enforce_point_limits(e, lim, OutOfLimits::Error, "f.bin"); });
    EXPECT_EQ(msg.rfind("f.bin: point 17: intensity (column 3) 1e+30 outside the plausible range", 0), 0u) << msg;
    EXPECT_NE(msg.find("ON_VIOLATION"), std::string::npos) << msg;

    PointCloud c = base;
    enforce_point_limits(c, lim, OutOfLimits::Clip, "clip.bin");
    ASSERT_EQ(c.size(), 40);
    EXPECT_EQ(c.point(17)[3], 1e6f);
    EXPECT_EQ(c.point(30)[1], -1000.f);
    EXPECT_EQ(c.point(16)[3], 0.5f);
    EXPECT_FALSE(find_out_of_limits(c, lim).any());

    PointCloud d = base;
    enforce_point_limits(d, lim, OutOfLimits::Drop, "drop.bin");
    ASSERT_EQ(d.size(), 38);
    ASSERT_EQ(d.ring.size(), 38u);
    EXPECT_EQ(d.point(17)[0], 18.f);  // point 18 moved up, with its ring
    EXPECT_EQ(d.ring[17], 18);
    EXPECT_EQ(d.ring[28], 29);
    EXPECT_EQ(d.ring[29], 31);

    EXPECT_TRUE(warn_once("some-file", "first"));  // said once per file
    EXPECT_FALSE(warn_once("some-file", "second"));
    EXPECT_EQ(out_of_limits_from_name("drop"), OutOfLimits::Drop);
    EXPECT_THROW(out_of_limits_from_name("ignore"), Error);
    PointLimits bad;
    bad.intensity_min = 2, bad.intensity_max = 1;
    EXPECT_THROW(validate_point_limits(bad, "x"), Error);
}

TEST(PointLimits, CheckReportsTheFilePointAndByteOffset) {
    ScratchDir d;
    const std::string root = make_root(d, 3);
    ASSERT_TRUE(check_kitti_dataset(root).ok());
    const std::string f = d / "training/velodyne/000001.bin";
    PointCloud pc = read_kitti_velodyne(f);
    pc.point(17)[3] = 1e30f;  // one absurd intensity in an otherwise valid frame
    write_kitti_velodyne(f, pc);
    const KittiCheckReport r = check_kitti_dataset(root);
    EXPECT_EQ(r.errors, 1);
    ASSERT_EQ(r.issues.size(), 1u);
    EXPECT_EQ(r.issues[0].file, f);
    EXPECT_EQ(r.issues[0].location, "byte offset 284");  // (17 * 4 + 3) * 4
    EXPECT_EQ(r.issues[0].message, "point 17: intensity (column 3) 1e+30 outside the plausible range [0, 1e+06] "
                                   "(1 point in all)");
    KittiCheckOptions wide;
    wide.point_limits.intensity_max = 1e31;
    EXPECT_TRUE(check_kitti_dataset(root, wide).ok());
}

TEST(PointLimits, KittiDatasetAppliesThePolicy) {
    ScratchDir d;
    const std::string root = make_root(d, 2);
    const std::string f = d / "training/velodyne/000000.bin";
    PointCloud pc = read_kitti_velodyne(f);
    pc.point(5)[2] = 1e20f;
    write_kitti_velodyne(f, pc);
    KittiDatasetOptions o;
    o.split = "";  // every frame of the velodyne folder (the root has no ImageSets/)
    const std::string msg = error_of([&] { KittiDataset(root, o).load(0); });
    EXPECT_EQ(msg.rfind(f + ": point 5: z = 1e+20 m outside the plausible range [-1000, 1000]", 0), 0u) << msg;
    EXPECT_EQ(KittiDataset(root, o).load(1).points.size(), 40);
    o.on_out_of_limits = OutOfLimits::Drop;
    EXPECT_EQ(KittiDataset(root, o).load(0).points.size(), 39);
    o.on_out_of_limits = OutOfLimits::Clip;
    const KittiFrame k = KittiDataset(root, o).load(0);
    EXPECT_EQ(k.points.size(), 40);
    EXPECT_EQ(k.points.point(5)[2], 1000.f);
}

TEST(SingularCalib, ReaderRefusesItNamingTheFileAndMatrix) {
    ScratchDir d;
    const std::string root = make_root(d, 1);
    const std::string f = d / "training/calib/000000.txt";
    const std::string good = lsf::test::read_raw(f);
    ASSERT_NO_THROW(read_kitti_calib(f));
    struct Case { const char* key; const char* values; };
    for (const Case& c : {Case{"R0_rect:", "0 0 0 0 0 0 0 0 0"}, Case{"Tr_velo_to_cam:", "1 0 0 0 1 0 0 0 1 0 0 0"},
                          Case{"P2:", "721.5 0 609.6 0 0 721.5 172.9 0 0 0 0 0"}}) {
        std::string t = good;
        const size_t at = t.find(c.key), eol = t.find('\n', at);
        t.replace(at, eol - at, std::string(c.key) + " " + c.values);
        lsf::test::write_raw(f, t);
        const std::string msg = error_of([&] { read_kitti_calib(f); });
        const std::string key(c.key, std::strlen(c.key) - 1);
        EXPECT_EQ(msg.rfind(f + ": " + key + " is singular", 0), 0u) << msg;
    }
}

TEST(SingularCalib, CheckNamesTheFileAndGoesOn) {
    ScratchDir d;
    const std::string root = make_root(d, 3);
    const std::string calib = d / "training/calib/000000.txt";
    std::string t = lsf::test::read_raw(calib);
    const size_t at = t.find("R0_rect:"), eol = t.find('\n', at);
    t.replace(at, eol - at, "R0_rect: 0 0 0 0 0 0 0 0 0");
    lsf::test::write_raw(calib, t);
    lsf::test::write_raw(d / "training/label_2/000002.txt", "Car 0 0\n");  // a later, unrelated error
    const KittiCheckReport r = check_kitti_dataset(root);
    EXPECT_EQ(r.frames, 3);
    ASSERT_EQ(r.errors, 2);
    EXPECT_EQ(r.issues[0].file, calib);
    EXPECT_NE(r.issues[0].message.find("R0_rect is singular"), std::string::npos) << r.issues[0].message;
    EXPECT_EQ(r.issues[1].file, d / "training/label_2/000002.txt");
}

TEST(DirectoryAsFile, ReadersSayItIsADirectory) {
    ScratchDir d;
    const std::string msg = error_of([&] { read_file_bytes(d.path); });
    EXPECT_EQ(msg.rfind(d.path + ": is a directory", 0), 0u) << msg;
    EXPECT_THROW(read_kitti_velodyne(d.path), Error);
}
