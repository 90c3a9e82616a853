// DetectionDataset on a tiny simulated KITTI-format root (lib/sim writes it into a temp folder):
// class filtering, used features, training augmentation that keeps boxes consistent with their
// points, per-item seeding, voxelisation, gt_sampling from a database (a missing database reported with the
// command that builds it), and one SECONDNet step on a batch built from it.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "detectors/config/config.h"
#include "detectors/datasets/dataset.h"
#include "detectors/second_net.h"
#include "lib/augment/gt_sampling.h"
#include "lib/autograd/autograd.h"
#include "lib/geometry/iou.h"
#include "lib/geometry/transforms.h"
#include "tests/detectors/sim_fixture.h"

using namespace lsf;
using namespace lsf::det;
using namespace lsf::det::test;

TEST(Dataset, SimulatedRootToBatch) {
    const std::string root = make_sim_root("dataset");
    DetectorConfig c = tiny_sim_second();
    DetectionDataset test_set(c, root, false);
    ASSERT_EQ(test_set.size(), 2);
    FrameData f = test_set.get_item(0, 1, 0);
    EXPECT_EQ(f.num_point_features, 4);
    EXPECT_GT(f.voxels.num_voxels, 100);
    for (int l : f.gt.labels) EXPECT_EQ(l, 1);  // Car only (Pedestrians dropped)
    EXPECT_GE(f.gt.count(), 1);

    DetectionDataset train_set(c, root, true);
    FrameData a = train_set.get_item(0, 7, 3), b = train_set.get_item(0, 7, 3), e = train_set.get_item(0, 7, 4);
    EXPECT_EQ(a.points, b.points);  // same (seed, epoch, index): same sample
    EXPECT_NE(a.points, e.points);  // another epoch: another augmentation
    // after augmentation the points of each box are still inside it (global transforms move both)
    int inside = 0;
    for (int64_t g = 0; g < a.gt.count(); ++g) {
        const float* q = &a.gt.boxes[size_t(g * 7)];
        const Box3D box{q[0], q[1], q[2], q[3], q[4], q[5], q[6]};
        for (size_t p = 0; p < a.points.size(); p += 4) inside += point_in_box(box, a.points[p], a.points[p + 1], a.points[p + 2]);
    }
    EXPECT_GT(inside, 20);

    Batch batch;
    batch.frames = {a, train_set.get_item(1, 7, 3)};
    Rng rng(1);
    SECONDNet net(c, rng);
    RpnLoss l = net.loss(net.forward(batch.voxels()), batch.gt());
    EXPECT_TRUE(std::isfinite(l.total.item()));
    EXPECT_GT(l.total.item(), 0.0);

    std::filesystem::remove_all(root);
}

// Counts the points (x y z + features, dim floats each) inside box q (7 floats).
static int points_inside(const std::vector<float>& pts, int dim, const float* q) {
    const Box3D box{q[0], q[1], q[2], q[3], q[4], q[5], q[6]};
    int n = 0;
    for (size_t p = 0; p < pts.size(); p += size_t(dim)) n += point_in_box(box, pts[p], pts[p + 1], pts[p + 2]);
    return n;
}

TEST(Dataset, GtSamplingPastesDatabaseObjects) {
    const std::string root = make_sim_root("gtsample", 3);
    DetectorConfig kitti = load_config(cfg_path("kitti_models/second.yaml"));  // gt_sampling is enabled there
    kitti.data_config.fov_points_only = false;
    std::filesystem::remove(root + "/lsf_gt_database_train.bin");  // written by make_sim_root
    try {  // no database: the error names the file and the command that builds it
        DetectionDataset bad(kitti, root, true);
        FAIL() << "expected an error for the missing gt database";
    } catch (const Error& err) {
        const std::string w = err.what();
        EXPECT_NE(w.find(root + "/lsf_gt_database_train.bin"), std::string::npos) << w;
        EXPECT_NE(w.find("lsf gt-database " + root), std::string::npos) << w;
    }
    KittiDatasetOptions o;
    o.fov_points_only = false;
    augment::save_gt_database(root + "/lsf_gt_database_train.bin", augment::build_gt_database(KittiDataset(root, o)));

    for (const char* a : {"random_world_flip", "random_world_rotation", "random_world_scaling"})
        kitti.data_config.data_augmentor.disable_aug_list.push_back(a);  // frames differ by the pasted objects only
    DetectionDataset with(kitti, root, true);
    DetectorConfig plain = kitti;
    plain.data_config.data_augmentor.disable_aug_list.push_back("gt_sampling");
    DetectionDataset without(plain, root, true);
    int added = 0;
    for (int64_t i = 0; i < with.size(); ++i) {
        const FrameData a = with.get_item(i, 5, 1), b = without.get_item(i, 5, 1);
        EXPECT_EQ(a.points, with.get_item(i, 5, 1).points);  // seeded: the same paste again
        added += int(a.gt.count() - b.gt.count());
        EXPECT_GE(a.gt.count(), b.gt.count());
        for (int64_t g = 0; g < b.gt.count(); ++g) EXPECT_EQ(a.gt.labels[size_t(g)], b.gt.labels[size_t(g)]);
        for (int64_t g = b.gt.count(); g < a.gt.count(); ++g) {  // pasted after the frame's own boxes
            EXPECT_GE(a.gt.labels[size_t(g)], 1);
            EXPECT_LE(a.gt.labels[size_t(g)], 3);
            // with their points (filter_by_min_points: 5), which lie inside no other box
            EXPECT_GE(points_inside(a.points, a.num_point_features, &a.gt.boxes[size_t(g * 7)]), 5) << "box " << g;
        }
        for (int64_t g = 0; g < a.gt.count(); ++g)  // pasted boxes never overlap another box
            for (int64_t h = g + 1; h < a.gt.count(); ++h) {
                const float *p = &a.gt.boxes[size_t(g * 7)], *q = &a.gt.boxes[size_t(h * 7)];
                EXPECT_EQ(iou_bev(Box3D{p[0], p[1], p[2], p[3], p[4], p[5], p[6]},
                                  Box3D{q[0], q[1], q[2], q[3], q[4], q[5], q[6]}), 0.0);
            }
    }
    EXPECT_GE(added, 2);  // the other frames' objects fit beside each frame's own
    std::filesystem::remove_all(root);
}

TEST(Dataset, TwoClassHeadTrainsOnCarsAndPedestrians) {
    const std::string root = make_sim_root("dataset2");
    DetectorConfig c = tiny_sim_second();
    apply_overrides(c, {"CLASS_NAMES=Car,Pedestrian"});
    AnchorGeneratorConfig ped = c.model.dense_head.anchor_generator_config.at(0);
    ped.class_name = "Pedestrian";
    ped.anchor_sizes = {{0.8, 0.6, 1.73}};
    ped.anchor_bottom_heights = {-0.6};
    ped.matched_threshold = 0.5;
    ped.unmatched_threshold = 0.35;
    c.model.dense_head.anchor_generator_config.push_back(ped);
    DetectionDataset data(c, root, false);
    Batch b;
    for (int64_t i = 0; i < data.size(); ++i) b.frames.push_back(data.get_item(i, 1, 0));
    int peds = 0;
    for (const FrameData& f : b.frames)
        for (int l : f.gt.labels) peds += l == 2;
    EXPECT_GE(peds, 1);
    Rng rng(2);
    SECONDNet net(c, rng);
    EXPECT_EQ(net.dense_head().anchors().num_anchors_per_location, 4);
    EXPECT_EQ(net.dense_head().num_class(), 2);
    const std::vector<AnchorTargets> t = net.dense_head().assign_targets(b.gt());
    int ped_pos = 0;
    for (const AnchorTargets& a : t)
        for (int32_t l : a.labels) ped_pos += l == 2;
    EXPECT_GE(ped_pos, 1);  // pedestrians match pedestrian anchors
    RpnLoss l = net.dense_head().loss(net.forward(b.voxels()).rpn, t);
    EXPECT_TRUE(std::isfinite(l.total.item()));
    backward(l.total);
    std::filesystem::remove_all(root);
}

TEST(Dataset, FrameFromCloudSelectsUsedFeatures) {
    DetectorConfig c = tiny_sim_second();
    PointCloud pc;
    pc.dim = 4;
    for (int i = 0; i < 200; ++i) pc.data.insert(pc.data.end(), {5.f + 0.1f * float(i % 50), float(i / 50), -1.f, 0.25f});
    FrameData f = frame_from_cloud(c, pc);
    EXPECT_EQ(f.num_point_features, 4);
    EXPECT_GT(f.voxels.num_voxels, 10);
    apply_overrides(c, {"DATA_CONFIG.POINT_FEATURE_ENCODING.used_feature_list=x,y,z"});
    EXPECT_EQ(frame_from_cloud(c, pc).num_point_features, 3);
    pc.dim = 2;
    pc.data.resize(400);
    EXPECT_THROW(frame_from_cloud(c, pc), Error);
}
