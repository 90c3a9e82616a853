// KITTI files: the real frames (point counts from the file sizes, labels, calib, labels that
// convert to LiDAR boxes holding the points SOURCE.md lists), exact round trips of every writer,
// and readers' errors naming file and line.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>

#include "lib/core/check.h"
#include "lib/geometry/transforms.h"
#include "lib/io/kitti.h"
#include "tests/io/io_test_util.h"

using namespace lsf;
using lsf::test::error_of;
using lsf::test::ScratchDir;

namespace {

const std::string kPr653 = "kitti_openpcdet_pr653/training";

int count_in(const PointCloud& pc, const Box3D& b) {
    int n = 0;
    for (int64_t i = 0; i < pc.size(); ++i) n += point_in_box(b, pc.point(i)[0], pc.point(i)[1], pc.point(i)[2]);
    return n;
}

}  // namespace

TEST(KittiReal, VelodyneLoadsWithExactPointCounts) {
    std::string dir = lsf::test::real_dir(kPr653 + "/velodyne");
    LSF_REQUIRE_REAL(dir);
    const int64_t expected[6] = {115384, 120268, 126891, 113110, 115976, 125086};  // SOURCE.md
    for (int f = 0; f < 6; ++f) {
        std::string path = dir + "/" + kitti_frame_id(f) + ".bin";
        int64_t bytes = int64_t(std::filesystem::file_size(path));
        PointCloud pc = read_kitti_velodyne(path);
        EXPECT_EQ(pc.dim, 4);
        EXPECT_EQ(pc.size(), bytes / 16) << path;
        EXPECT_EQ(pc.size(), expected[f]) << path;
        EXPECT_FALSE(pc.has_ring());
        float rmin = 1e9f, rmax = -1e9f;
        for (int64_t i = 0; i < pc.size(); ++i) rmin = std::min(rmin, pc.point(i)[3]), rmax = std::max(rmax, pc.point(i)[3]);
        EXPECT_GE(rmin, 0.f);
        EXPECT_LE(rmax, 1.f);
    }
    std::string reduced = lsf::test::real_dir("kitti_pointpillars_demo/training/velodyne_reduced/000134.bin");
    LSF_REQUIRE_REAL(reduced);
    EXPECT_EQ(read_kitti_velodyne(reduced).size(), 305552 / 16);
    EXPECT_EQ(read_kitti_velodyne(reduced).size(), 19097);
}

TEST(KittiReal, CalibAndLabelsParse) {
    std::string root = lsf::test::real_dir(kPr653);
    LSF_REQUIRE_REAL(root);
    KittiCalibFile c0 = read_kitti_calib_file(root + "/calib/000000.txt");
    EXPECT_TRUE(c0.has_P0 && c0.has_P1 && c0.has_P3 && c0.has_Tr_imu_to_velo);
    EXPECT_DOUBLE_EQ(c0.P2[0], 707.0493);
    Calib c1 = read_kitti_calib(root + "/calib/000001.txt");
    EXPECT_DOUBLE_EQ(c1.P2[0], 721.5377);
    EXPECT_DOUBLE_EQ(c1.P2[3], 44.85728);
    EXPECT_DOUBLE_EQ(c1.R0_rect[8], 0.9999631);
    EXPECT_DOUBLE_EQ(c1.Tr_velo_to_cam[11], -0.2717806);

    std::vector<KittiObject> l1 = read_kitti_label(root + "/label_2/000001.txt");
    ASSERT_EQ(l1.size(), 7u);
    EXPECT_EQ(l1[0].type, "Truck");
    EXPECT_DOUBLE_EQ(l1[0].alpha, -1.57);
    EXPECT_DOUBLE_EQ(l1[0].bbox[2], 629.75);
    EXPECT_DOUBLE_EQ(l1[0].box.h, 2.85);
    EXPECT_DOUBLE_EQ(l1[0].box.l, 12.34);
    EXPECT_DOUBLE_EQ(l1[0].box.z, 69.44);
    EXPECT_DOUBLE_EQ(l1[0].box.ry, -1.56);
    EXPECT_EQ(l1[2].occluded, 3);
    EXPECT_FALSE(l1[0].has_score);
    EXPECT_EQ(l1[3].type, "DontCare");
    EXPECT_EQ(l1[3].occluded, -1);
    // Totals over the 6 frames (SOURCE.md): 5 Car, 2 Pedestrian, 1 Cyclist, 1 Truck, 1 Misc, 15 DontCare.
    std::map<std::string, int> n;
    for (int f = 0; f < 6; ++f)
        for (const KittiObject& o : read_kitti_label(root + "/label_2/" + kitti_frame_id(f) + ".txt")) n[o.type]++;
    EXPECT_EQ(n, (std::map<std::string, int>{{"Car", 5}, {"Pedestrian", 2}, {"Cyclist", 1}, {"Truck", 1},
                                              {"Misc", 1}, {"DontCare", 15}}));
}

TEST(KittiReal, LabelsConvertToLidarBoxesHoldingThePoints) {
    std::string root = lsf::test::real_dir(kPr653);
    LSF_REQUIRE_REAL(root);
    // Points inside each non-DontCare box, in label order (SOURCE.md "pts in box").
    const std::vector<std::vector<int>> expected = {{377}, {71, 9, 18}, {1349, 67}, {674}, {78, 26}, {70}};
    for (int f = 0; f < 6; ++f) {
        std::string id = kitti_frame_id(f);
        PointCloud pc = read_kitti_velodyne(root + "/velodyne/" + id + ".bin");
        Calib calib = read_kitti_calib(root + "/calib/" + id + ".txt");
        std::vector<int> got;
        for (const KittiObject& o : read_kitti_label(root + "/label_2/" + id + ".txt"))
            if (o.type != "DontCare") got.push_back(count_in(pc, camera_to_lidar(o.box, calib)));
        EXPECT_EQ(got, expected[size_t(f)]) << "frame " << id;
    }
    std::string demo = lsf::test::real_dir("kitti_pointpillars_demo/training");
    LSF_REQUIRE_REAL(demo);
    PointCloud pc = read_kitti_velodyne(demo + "/velodyne_reduced/000134.bin");
    Calib calib = read_kitti_calib(demo + "/calib/000134.txt");
    std::vector<int> cars;
    for (const KittiObject& o : read_kitti_label(demo + "/label_2/000134.txt"))
        if (o.type == "Car") cars.push_back(count_in(pc, camera_to_lidar(o.box, calib)));
    EXPECT_EQ(cars, (std::vector<int>{570, 11, 3}));
}

TEST(KittiRoundTrip, LabelsResultsCalibSplitsVelodyneRing) {
    std::string root = lsf::test::real_dir(kPr653);
    LSF_REQUIRE_REAL(root);
    ScratchDir d;
    // Label: real file -> write (exact) -> read: identical objects; with precision 2 the text is KITTI's own.
    std::vector<KittiObject> l1 = read_kitti_label(root + "/label_2/000001.txt");
    write_kitti_label(d / "l.txt", l1);
    std::vector<KittiObject> back = read_kitti_label(d / "l.txt");
    ASSERT_EQ(back.size(), l1.size());
    for (size_t i = 0; i < l1.size(); ++i) EXPECT_EQ(format_kitti_object(back[i], false), format_kitti_object(l1[i], false));
    EXPECT_EQ(format_kitti_object(l1[1], false, 2), "Car 0.00 0 1.85 387.63 181.54 423.81 203.12 1.67 1.87 3.69 "
                                                    "-16.53 2.39 58.49 1.57");
    // Result: awkward doubles survive exactly; an empty result file = no detections.
    KittiObject r;
    r.type = "Car";
    r.truncated = -1;
    r.occluded = -1;
    r.alpha = 0.1 + 0.2;
    r.bbox = {1.0 / 3, 2e-9, 1242.123456789, 375};
    r.box = {1.5, 1.6, 3.9, -0.3333333333333, 1.72, 12.000000000001, -M_PI};
    r.score = 0.987654321;
    r.has_score = true;
    write_kitti_result(d / "r.txt", {r, r});
    std::vector<KittiObject> rb = read_kitti_result(d / "r.txt");
    ASSERT_EQ(rb.size(), 2u);
    EXPECT_EQ(rb[1].alpha, r.alpha);
    EXPECT_EQ(rb[1].bbox, r.bbox);
    EXPECT_EQ(rb[1].box.z, r.box.z);
    EXPECT_EQ(rb[1].box.ry, r.box.ry);
    EXPECT_EQ(rb[1].score, r.score);
    EXPECT_EQ(rb[1].occluded, -1);
    EXPECT_EQ(format_kitti_object(r, true, 4),
              "Car -1.0000 -1 0.3000 0.3333 0.0000 1242.1235 375.0000 1.5000 1.6000 3.9000 -0.3333 1.7200 12.0000 "
              "-3.1416 0.9877");
    write_kitti_result(d / "empty.txt", {});
    EXPECT_EQ(std::filesystem::file_size(d / "empty.txt"), 0u);
    EXPECT_TRUE(read_kitti_result(d / "empty.txt").empty());
    // Calib: every matrix exact; a plain Calib is completed so KITTI tools can read it.
    KittiCalibFile c = read_kitti_calib_file(root + "/calib/000001.txt");
    write_kitti_calib(d / "c.txt", c);
    KittiCalibFile cb = read_kitti_calib_file(d / "c.txt");
    EXPECT_EQ(cb.P0, c.P0);
    EXPECT_EQ(cb.P1, c.P1);
    EXPECT_EQ(cb.P2, c.P2);
    EXPECT_EQ(cb.P3, c.P3);
    EXPECT_EQ(cb.R0_rect, c.R0_rect);
    EXPECT_EQ(cb.Tr_velo_to_cam, c.Tr_velo_to_cam);
    EXPECT_EQ(cb.Tr_imu_to_velo, c.Tr_imu_to_velo);
    write_kitti_calib(d / "c2.txt", c.calib());
    KittiCalibFile c2 = read_kitti_calib_file(d / "c2.txt");
    EXPECT_EQ(c2.P2, c.P2);
    EXPECT_EQ(c2.P0, c.P2);
    EXPECT_EQ(c2.Tr_imu_to_velo, (std::array<double, 12>{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0}));
    // ImageSets, velodyne, ring.
    write_image_set(d / "train.txt", {"000000", "000003", "000005"});
    EXPECT_EQ(lsf::test::read_raw(d / "train.txt"), "000000\n000003\n000005\n");
    EXPECT_EQ(read_image_set(d / "train.txt"), (std::vector<std::string>{"000000", "000003", "000005"}));
    PointCloud pc = read_kitti_velodyne(root + "/velodyne/000003.bin");
    write_kitti_velodyne(d / "v.bin", pc);
    EXPECT_EQ(lsf::test::read_raw(d / "v.bin"), lsf::test::read_raw(root + "/velodyne/000003.bin"));
    std::vector<uint8_t> ring(size_t(pc.size()));
    for (size_t i = 0; i < ring.size(); ++i) ring[i] = uint8_t(i % 64);
    write_kitti_ring(d / "ring.bin", ring);
    EXPECT_EQ(read_kitti_ring(d / "ring.bin", pc.size()), ring);
    EXPECT_NE(error_of([&] { read_kitti_ring(d / "ring.bin", pc.size() + 1); }).find("ring bytes but the point cloud"),
              std::string::npos);
    EXPECT_EQ(kitti_frame_id(42), "000042");
}

TEST(KittiErrors, LabelLinesNameFileAndLine) {
    auto err = [](const std::string& text, bool result = false) {
        return error_of([&] { parse_kitti_objects(text, result, "f.txt"); });
    };
    const std::string ok = "Car 0.00 0 1.85 387.63 181.54 423.81 203.12 1.67 1.87 3.69 -16.53 2.39 58.49 1.57\n";
    EXPECT_EQ(err(ok + "\n" + ok), "");
    EXPECT_NE(err(ok + "Car 0.00 0 1.85 387.63\n").find("f.txt:2: 5 fields, expected 15"), std::string::npos);
    EXPECT_NE(err(ok + ok + "Bus 0.00 0 1.85 387.63 181.54 423.81 203.12 1.67 1.87 3.69 -16.53 2.39 58.49 1.57\n")
                  .find("f.txt:3: unknown class 'Bus'"),
              std::string::npos);
    EXPECT_NE(err("Car 0.00 0 1.85 387.63 181.54 423.81 203.12 1.67 x 3.69 -16.53 2.39 58.49 1.57\n")
                  .find("f.txt:1: field 10 (w) is not a finite number: 'x'"),
              std::string::npos);
    EXPECT_NE(err("Car 0.00 0 nan 387.63 181.54 423.81 203.12 1.67 1.87 3.69 -16.53 2.39 58.49 1.57\n")
                  .find("field 4 (alpha)"),
              std::string::npos);
    EXPECT_NE(err("Car 0.00 0.5 1.85 387.63 181.54 423.81 203.12 1.67 1.87 3.69 -16.53 2.39 58.49 1.57\n")
                  .find("occluded must be an integer"),
              std::string::npos);
    EXPECT_NE(err(ok, true).find("f.txt:1: 15 fields, expected 16"), std::string::npos);  // a result needs a score
    EXPECT_EQ(err("Car 0.00 0 1.85 387.63 181.54 423.81 203.12 1.67 1.87 3.69 -16.53 2.39 58.49 1.57 0.5\n", true),
              "");
}

TEST(KittiErrors, CalibAndSplitFiles) {
    auto cerr = [](const std::string& t) { return error_of([&] { parse_kitti_calib(t, "c.txt"); }); };
    const std::string p2 = "P2: 1 0 0 0 0 1 0 0 0 0 1 0\n", r0 = "R0_rect: 1 0 0 0 1 0 0 0 1\n",
                      tr = "Tr_velo_to_cam: 0 -1 0 0 0 0 -1 0 1 0 0 0\n";
    EXPECT_EQ(cerr(p2 + r0 + tr), "");
    EXPECT_NE(cerr(p2 + tr).find("c.txt: missing R0_rect"), std::string::npos);
    EXPECT_NE(cerr(p2 + "R0_rect: 1 0 0 0 1 0 0 0\n" + tr).find("c.txt:2: R0_rect has 8 numbers, expected 9"),
              std::string::npos);
    EXPECT_NE(cerr(p2 + r0 + "Tr_velo_to_cam: 0 -1 0 0 0 0 inf 0 1 0 0 0\n").find("c.txt:3: Tr_velo_to_cam value 7"),
              std::string::npos);
    EXPECT_NE(cerr(p2 + r0 + tr + p2).find("c.txt:4: P2 given twice"), std::string::npos);
    EXPECT_NE(cerr("garbage\n").find("c.txt:1: expected 'KEY: values'"), std::string::npos);
    EXPECT_NE(cerr("K: 1\n").find("c.txt:1: unknown calibration key 'K'"), std::string::npos);
    auto serr = [](const std::string& t) { return error_of([&] { parse_image_set(t, "s.txt"); }); };
    EXPECT_NE(serr("000001\n000002 000003\n").find("s.txt:2: expected one frame id per line"), std::string::npos);
    EXPECT_NE(serr("000001\n000001\n").find("s.txt:2: frame id 000001 listed twice"), std::string::npos);
    EXPECT_NE(serr("00/01\n").find("s.txt:1: bad frame id"), std::string::npos);
}
