// KittiDataset on the real frames: all frames without a split file, split files, class filter,
// MIN_POINTS_OF_GT, range and FOV crops (checked against loops written here from the calib
// matrices), the ring side file following the crops, and lazy opening of a 20k-frame split.
#include <gtest/gtest.h>

#include <filesystem>

#include "lib/core/check.h"
#include "lib/io/kitti_dataset.h"
#include "tests/io/io_test_util.h"

using namespace lsf;
using lsf::test::error_of;
using lsf::test::ScratchDir;
namespace fs = std::filesystem;

namespace {

// A KITTI root whose files are symlinks to the real frames (nothing copied).
void link_frames(const std::string& root, const std::string& real_training, const std::vector<std::string>& ids,
                 const std::string& vel = "velodyne") {
    for (const char* sub : {"velodyne", "label_2", "calib", "image_2"}) fs::create_directories(root + "/training/" + sub);
    for (const std::string& id : ids) {
        fs::create_symlink(real_training + "/" + vel + "/" + id + ".bin", root + "/training/velodyne/" + id + ".bin");
        fs::create_symlink(real_training + "/label_2/" + id + ".txt", root + "/training/label_2/" + id + ".txt");
        fs::create_symlink(real_training + "/calib/" + id + ".txt", root + "/training/calib/" + id + ".txt");
        fs::create_symlink(real_training + "/image_2/" + id + ".png", root + "/training/image_2/" + id + ".png");
    }
}

// FOV test written out from docs/geometry.md: X = P2 · R0 · Tr · [x y z 1].
bool in_fov(const Calib& c, const float* p, int w, int h) {
    double v[3], r[3], q[3];
    for (int i = 0; i < 3; ++i)
        v[i] = c.Tr_velo_to_cam[size_t(4 * i)] * p[0] + c.Tr_velo_to_cam[size_t(4 * i + 1)] * p[1] +
               c.Tr_velo_to_cam[size_t(4 * i + 2)] * p[2] + c.Tr_velo_to_cam[size_t(4 * i + 3)];
    for (int i = 0; i < 3; ++i)
        r[i] = c.R0_rect[size_t(3 * i)] * v[0] + c.R0_rect[size_t(3 * i + 1)] * v[1] + c.R0_rect[size_t(3 * i + 2)] * v[2];
    for (int i = 0; i < 3; ++i)
        q[i] = c.P2[size_t(4 * i)] * r[0] + c.P2[size_t(4 * i + 1)] * r[1] + c.P2[size_t(4 * i + 2)] * r[2] +
               c.P2[size_t(4 * i + 3)];
    double u = q[0] / q[2], vv = q[1] / q[2], depth = q[2] - c.P2[11];
    return u >= 0 && u < w && vv >= 0 && vv < h && depth >= 0;
}

}  // namespace

KittiDatasetOptions all_frames() {
    KittiDatasetOptions o;
    o.split = kAllFrames;
    return o;
}

TEST(KittiDataset, AllFramesWithoutSplitFileAndLazyLoad) {
    std::string root = lsf::test::real_dir("kitti_openpcdet_pr653");
    LSF_REQUIRE_REAL(root);
    KittiDataset ds(root, all_frames());
    ASSERT_EQ(ds.size(), 6);
    EXPECT_EQ(ds.id(0), "000000");
    EXPECT_EQ(ds.id(5), "000005");
    KittiFrame f = ds.load(1);
    EXPECT_EQ(f.points.size(), 120268);
    ASSERT_EQ(f.objects.size(), 3u);  // DontCare dropped
    EXPECT_EQ(f.objects[0].type, "Truck");
    EXPECT_EQ(f.num_points_in_box, (std::vector<int>{71, 9, 18}));
    EXPECT_NEAR(f.boxes[0].l, 12.34, 1e-12);
    EXPECT_THROW(ds.load(6), Error);
}

TEST(KittiDataset, ClassFilterAndMinPointsOfGt) {
    std::string root = lsf::test::real_dir("kitti_openpcdet_pr653");
    LSF_REQUIRE_REAL(root);
    KittiDatasetOptions o = all_frames();
    o.classes = {"Car", "Cyclist"};
    KittiDataset ds(root, o);
    KittiFrame f = ds.load(1);
    ASSERT_EQ(f.objects.size(), 2u);
    EXPECT_EQ(f.objects[0].type, "Car");
    EXPECT_EQ(f.objects[1].type, "Cyclist");
    o.classes = {};
    o.min_points_of_gt = 20;  // Truck 71 stays, Car 9 and Cyclist 18 go
    KittiFrame g = KittiDataset(root, o).load(1);
    ASSERT_EQ(g.objects.size(), 1u);
    EXPECT_EQ(g.objects[0].type, "Truck");
    EXPECT_EQ(g.num_points_in_box, std::vector<int>{71});
    o.classes = {"DontCare"};
    o.min_points_of_gt = 0;
    EXPECT_EQ(KittiDataset(root, o).load(1).objects.size(), 4u);
}

TEST(KittiDataset, RangeAndFovCropsWithRingFollowing) {
    std::string real = lsf::test::real_dir("kitti_openpcdet_pr653/training");
    LSF_REQUIRE_REAL(real);
    ScratchDir d;
    link_frames(d.path, real, {"000000", "000001"});
    PointCloud full = read_kitti_velodyne(real + "/velodyne/000000.bin");
    std::vector<uint8_t> ring(size_t(full.size()));
    for (size_t i = 0; i < ring.size(); ++i) ring[i] = uint8_t((i * 7) % 64);
    fs::create_directories(d / "training/ring");
    write_kitti_ring(d / "training/ring/000000.bin", ring);
    Calib calib = read_kitti_calib(real + "/calib/000000.txt");

    KittiDatasetOptions o = all_frames();
    o.crop_range = true;
    o.point_cloud_range = {0, -40, -3, 70.4, 40, 1};  // OpenPCDet's KITTI range
    o.fov_points_only = true;
    KittiFrame f = KittiDataset(d.path, o).load(0);
    EXPECT_EQ(f.image_width, 1224);
    EXPECT_EQ(f.image_height, 370);
    // Oracle: the same filters written out here, in file order.
    std::vector<float> want;
    std::vector<uint8_t> want_ring;
    const auto& r = o.point_cloud_range;
    for (int64_t i = 0; i < full.size(); ++i) {
        const float* p = full.point(i);
        bool in_range = p[0] >= r[0] && p[0] <= r[3] && p[1] >= r[1] && p[1] <= r[4] && p[2] >= r[2] && p[2] <= r[5];
        if (!in_range || !in_fov(calib, p, 1224, 370)) continue;
        want.insert(want.end(), p, p + 4);
        want_ring.push_back(ring[size_t(i)]);
    }
    EXPECT_GT(want_ring.size(), 10000u);
    EXPECT_LT(want_ring.size(), size_t(full.size()) / 2);
    EXPECT_EQ(f.points.data, want);
    EXPECT_EQ(f.points.ring, want_ring);
    EXPECT_EQ(f.num_points_in_box, std::vector<int>{377});  // the pedestrian is in front of the camera

    // The FOV-cropped demo frame: every point of velodyne_reduced is already inside the FOV.
    std::string demo = lsf::test::real_dir("kitti_pointpillars_demo");
    LSF_REQUIRE_REAL(demo);
    KittiDatasetOptions od = all_frames();
    od.velodyne_dir = "velodyne_reduced";
    od.fov_points_only = true;
    KittiFrame g = KittiDataset(demo, od).load(0);
    EXPECT_EQ(g.id, "000134");
    EXPECT_GT(g.points.size(), 19097 * 99 / 100);
    EXPECT_LE(g.points.size(), 19097);
    EXPECT_EQ(g.objects.size(), 15u);
}

TEST(KittiDataset, SplitFileSelectsFramesAndTwentyThousandOpenLazily) {
    std::string real = lsf::test::real_dir("kitti_openpcdet_pr653/training");
    LSF_REQUIRE_REAL(real);
    ScratchDir d;
    link_frames(d.path, real, {"000000", "000001", "000002"});
    fs::create_directories(d / "ImageSets");
    write_image_set(d / "ImageSets/val.txt", {"000002", "000000"});
    KittiDatasetOptions o;
    o.split = "val";
    KittiDataset ds(d.path, o);
    EXPECT_EQ(ds.ids(), (std::vector<std::string>{"000002", "000000"}));
    EXPECT_EQ(ds.load(0).points.size(), 126891);
    o.split = "";  // "" and "all": every frame of velodyne/
    EXPECT_EQ(KittiDataset(d.path, o).size(), 3);
    o.split = kAllFrames;
    EXPECT_EQ(KittiDataset(d.path, o).size(), 3);

    std::vector<std::string> ids;
    for (int i = 0; i < 20000; ++i) ids.push_back(kitti_frame_id(i + 100));
    write_image_set(d / "ImageSets/big.txt", ids);
    o.split = "big";
    KittiDataset big(d.path, o);  // reads the split file only
    EXPECT_EQ(big.size(), 20000);
    EXPECT_EQ(big.id(19999), "020099");
    std::string e = error_of([&] { big.load(0); });
    EXPECT_NE(e.find("training/velodyne/000100.bin: cannot open"), std::string::npos) << e;
    EXPECT_NE(error_of([&] { KittiDataset(d / "nope"); }).find("not a KITTI root"), std::string::npos);
}

// A split name whose ImageSets file is missing is an error naming the file and the splits that
// exist, never "every frame" (validation frames included).
TEST(KittiDataset, MissingSplitFileIsAnErrorNotEveryFrame) {
    std::string real = lsf::test::real_dir("kitti_openpcdet_pr653/training");
    LSF_REQUIRE_REAL(real);
    ScratchDir d;
    link_frames(d.path, real, {"000000", "000001", "000002"});
    KittiDatasetOptions o;  // default split: train
    std::string e = error_of([&] { KittiDataset(d.path, o); });  // no ImageSets/ at all
    EXPECT_NE(e.find(d / "ImageSets/train.txt"), std::string::npos) << e;
    EXPECT_NE(e.find("splits here: none"), std::string::npos) << e;
    fs::create_directories(d / "ImageSets");
    write_image_set(d / "ImageSets/train.txt", {"000000", "000001"});
    write_image_set(d / "ImageSets/val.txt", {"000002"});
    for (const char* bad : {"trian", "nosuchsplit", "vall", "Train"}) {
        o.split = bad;
        e = error_of([&] { KittiDataset(d.path, o); });
        EXPECT_NE(e.find(d / "ImageSets" + "/" + bad + ".txt"), std::string::npos) << e;
        EXPECT_NE(e.find("splits here: train, val"), std::string::npos) << e;
    }
    o.split = "train";
    EXPECT_EQ(KittiDataset(d.path, o).size(), 2);
    EXPECT_EQ(list_splits(d.path), (std::vector<std::string>{"train", "val"}));
    write_image_set(d / "ImageSets/all.txt", {"000001"});  // an all.txt file is read like any split
    o.split = kAllFrames;
    EXPECT_EQ(KittiDataset(d.path, o).size(), 1);
}

TEST(KittiDataset, PngSize) {
    std::string png = lsf::test::real_dir("kitti_openpcdet_pr653/training/image_2/000001.png");
    LSF_REQUIRE_REAL(png);
    EXPECT_EQ(read_png_size(png), (std::array<int, 2>{1242, 375}));
    ScratchDir d;
    lsf::test::write_raw(d / "x.png", "GIF89a.................");
    EXPECT_NE(error_of([&] { read_png_size(d / "x.png"); }).find("x.png: not a PNG file"), std::string::npos);
}
