// Tests of the cross-domain settings (docs/eval.md, cross-domain protocol): SHIFT_COOR on simulated
// frames (points and GT moved at load, predictions shifted back onto the unshifted boxes), ST3D's
// FOV prediction filter against hand-placed centres, the config keys' checks, and ignored ground
// truth (negative labels, ST3D pseudo-labels) in AxisAlignedTargetAssigner and ProposalTargetLayer
// on constructed boxes.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "../test_util.h"
#include "detectors/config/config.h"
#include "detectors/config/grid_info.h"
#include "tests/detectors/assigner_fixture.h"
#include "detectors/datasets/dataset.h"
#include "detectors/datasets/kitti/cross_domain.h"
#include "detectors/dense_heads/anchor_head_single.h"
#include "detectors/roi_heads/target_assigner/proposal_target_layer.h"
#include "tests/detectors/sim_fixture.h"
#include "lib/geometry/transforms.h"

using namespace lsf;
using namespace lsf::det;
using namespace lsf::det::test;

TEST(ShiftCoor, PointsAndBoxesMoveAtLoadAndPredictionsComeBack) {
    const std::string root = make_sim_root("shift", 2);
    DetectorConfig plain = tiny_sim_second(), shifted = plain;
    apply_overrides(shifted, {"DATA_CONFIG.SHIFT_COOR=[0.5,-0.25,1.6]"});
    validate_config(shifted);
    const double s[3] = {0.5, -0.25, 1.6};
    for (bool training : {false, true}) {
        DetectionDataset a(plain, root, training), b(shifted, root, training);
        for (int64_t i = 0; i < a.size(); ++i) {
            const augment::AugFrame fa = a.load_frame(i), fb = b.load_frame(i);
            ASSERT_EQ(fa.points.size(), fb.points.size());  // the crops happen before the shift
            ASSERT_GT(fa.points.size(), 100);
            for (int64_t p = 0; p < fa.points.size(); ++p)
                for (int k = 0; k < fa.points.dim; ++k)
                    ASSERT_NEAR(fb.points.point(p)[k], fa.points.point(p)[k] + (k < 3 ? s[k] : 0.0), 1e-5) << p << " " << k;
            ASSERT_EQ(fa.boxes.size(), fb.boxes.size());
            ASSERT_GE(fa.boxes.size(), 1u);
            // The round trip: the shifted GT as predictions, back in the dataset's frame, equal the
            // unshifted GT within float tolerance (and nothing else changes).
            Detections d;
            for (const Box3D& q : fb.boxes) d.boxes.push_back(q), d.scores.push_back(0.5f), d.labels.push_back(1);
            to_dataset_frame(shifted.data_config, Calib{}, 0, 0, &d);
            ASSERT_EQ(d.boxes.size(), fa.boxes.size());
            for (size_t j = 0; j < d.boxes.size(); ++j) {
                const Box3D &p = d.boxes[j], &g = fa.boxes[j];
                EXPECT_NEAR(p.x, g.x, 1e-5);
                EXPECT_NEAR(p.y, g.y, 1e-5);
                EXPECT_NEAR(p.z, g.z, 1e-5);
                EXPECT_EQ(p.l, g.l);
                EXPECT_EQ(p.w, g.w);
                EXPECT_EQ(p.h, g.h);
                EXPECT_EQ(p.yaw, g.yaw);
            }
        }
    }
    // The network's input is the shifted frame: the processed GT rows carry the shift.
    DetectionDataset a(plain, root, false), b(shifted, root, false);
    const FrameData fa = a.get_item(0, 0, 0), fb = b.get_item(0, 0, 0);
    ASSERT_GE(fa.gt.count(), 1);
    ASSERT_EQ(fa.gt.count(), fb.gt.count());
    EXPECT_NEAR(fb.gt.boxes[2], fa.gt.boxes[2] + 1.6f, 1e-5);
    std::filesystem::remove_all(root);
}

TEST(ShiftCoor, FrameFromCloudShiftsToo) {
    DetectorConfig c = tiny_sim_second();
    c.data_config.fov_points_only = false;
    PointCloud pc;
    pc.dim = 4;
    pc.data = {10.f, 1.f, -1.f, 0.5f};
    apply_overrides(c, {"DATA_CONFIG.SHIFT_COOR=[0,0,1.5]"});
    const FrameData f = frame_from_cloud(c, pc);
    ASSERT_EQ(f.points.size(), 4u);
    EXPECT_FLOAT_EQ(f.points[2], 0.5f);
    EXPECT_FLOAT_EQ(f.points[0], 10.f);
}

namespace {

// KITTI's camera: x_cam = -y, y_cam = -z, z_cam = x; P2 focal 721.5377 at (609.5593, 172.854).
Calib kitti_like_calib() {
    Calib c;
    c.P2 = {721.5377, 0, 609.5593, 0, 0, 721.5377, 172.854, 0, 0, 0, 1, 0};
    c.R0_rect = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    c.Tr_velo_to_cam = {0, -1, 0, 0, 0, 0, -1, 0, 1, 0, 0, 0};
    return c;
}
// The LiDAR y at depth x whose centre projects to image column u (z = 0 -> row 172.854).
double y_for_column(double u, double x) { return -(u - 609.5593) * x / 721.5377; }

}  // namespace

TEST(FovFilter, KeepsCentresProjectingInsideTheImageWithAFivePixelMargin) {
    const int W = 1242, H = 375;
    Detections d;
    auto add = [&](double x, double y, double z, float score) {
        d.boxes.push_back({x, y, z, 3.9, 1.6, 1.5, 0.0});
        d.scores.push_back(score);
        d.labels.push_back(1);
    };
    add(10, y_for_column(-4.9, 10), 0, 0.9f);     // 4.9 px left of the image: kept
    add(10, y_for_column(-5.1, 10), 0, 0.8f);     // 5.1 px left: dropped
    add(20, y_for_column(W + 4.9, 20), 0, 0.7f);  // u < W + 5: kept
    add(20, y_for_column(W + 5.1, 20), 0, 0.6f);  // dropped
    add(-10, 0, 0, 0.5f);                         // behind the camera (depth < 0): dropped
    // row: v = 172.854 - 721.5377 z / x; 4.9 px below the bottom edge is kept, 5.1 px is not
    add(10, 0, -(H + 4.9 - 172.854) * 10 / 721.5377, 0.4f);
    add(10, 0, -(H + 5.1 - 172.854) * 10 / 721.5377, 0.3f);
    add(30, 0, 0, 0.2f);                          // the image centre: kept
    fov_filter_detections(&d, kitti_like_calib(), W, H);
    EXPECT_EQ(d.scores, (std::vector<float>{0.9f, 0.7f, 0.4f, 0.2f}));
    ASSERT_EQ(d.boxes.size(), 4u);
    EXPECT_EQ(d.labels.size(), 4u);
    EXPECT_DOUBLE_EQ(d.boxes[3].x, 30.0);

    // to_dataset_frame: the filter sees the unshifted centre (ST3D: SHIFT_COOR subtracted first). Both
    // boxes are 1.6 m above the two bottom-edge cases, so in the network's frame both project inside;
    // shifted back, only the one 4.9 px below the edge stays.
    DataConfig dc;
    dc.shift_coor = {0, 0, 1.6};
    dc.test.box_filter.fov_filter = true;
    Detections e;
    e.boxes = {{10, 0, -(H + 4.9 - 172.854) * 10 / 721.5377 + 1.6, 3.9, 1.6, 1.5, 0.0},
               {10, 0, -(H + 5.1 - 172.854) * 10 / 721.5377 + 1.6, 3.9, 1.6, 1.5, 0.0}};
    e.scores = {0.9f, 0.8f};
    e.labels = {1, 1};
    to_dataset_frame(dc, kitti_like_calib(), W, H, &e);
    ASSERT_EQ(e.boxes.size(), 1u);
    EXPECT_EQ(e.scores[0], 0.9f);
    dc.test.box_filter.fov_filter = false;  // off: every box stays
    Detections f = d;
    add(-10, 0, 0, 0.1f);
    to_dataset_frame(dc, kitti_like_calib(), 0, 0, &d);
    EXPECT_EQ(d.boxes.size(), f.boxes.size() + 1);
    EXPECT_THROW(fov_filter_detections(&f, kitti_like_calib(), 0, 0), Error);  // needs the image size
}

// TEST.EVAL_IN_RANGE: label objects (camera frame) placed by their LiDAR centre just inside and just
// outside a +-10 m range; the shift moves them before the test, DontCare regions stay.
TEST(EvalInRange, KeepsObjectsWhoseShiftedCentreIsInsideTheRangeInXAndY) {
    const Calib calib = kitti_like_calib();
    auto object = [&](const char* type, double x, double y) {
        KittiObject o;
        o.type = type;
        o.box = lidar_to_camera({x, y, -1.0, 3.9, 1.6, 1.5, 0.3}, calib);
        return o;
    };
    DataConfig dc;
    dc.point_cloud_range = {-10, -10, -3, 10, 10, 1};
    const std::vector<KittiObject> objs = {object("Car", 9.99, 0), object("Car", 10.0, 0), object("Car", 0, -10.0),
                                           object("Car", 0, -10.01), object("Pedestrian", -9.9, 9.9),
                                           object("DontCare", 50, 50)};
    std::vector<KittiObject> kept = objects_in_range(objs, calib, dc);
    ASSERT_EQ(kept.size(), 4u);  // x_max and y_min are half-open as the voxel grid: 10.0 out, -10.0 in
    EXPECT_NEAR(camera_to_lidar(kept[0].box, calib).x, 9.99, 1e-9);
    EXPECT_NEAR(camera_to_lidar(kept[1].box, calib).y, -10.0, 1e-9);
    EXPECT_EQ(kept[2].type, "Pedestrian");
    EXPECT_EQ(kept[3].type, "DontCare");
    dc.shift_coor = {0.5, 0, -0.47};  // the model sees x + 0.5: the car at 9.99 leaves, z does not matter
    kept = objects_in_range(objs, calib, dc);
    ASSERT_EQ(kept.size(), 3u);
    EXPECT_NEAR(camera_to_lidar(kept[0].box, calib).y, -10.0, 1e-9);
}

namespace {
template <class F> void expect_throw_contains(const F& f, const std::string& what) {
    try {
        f();
        ADD_FAILURE() << "no error, expected one naming " << what;
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
}
}  // namespace

TEST(CrossDomainConfig, KeysAreCheckedAndRoundTrip) {
    DetectorConfig c = tiny_sim_second();
    EXPECT_TRUE(c.data_config.shift_coor.empty());
    EXPECT_EQ(c.data_config.eval_mode, "kitti");
    EXPECT_FALSE(c.data_config.test.box_filter.fov_filter);
    apply_overrides(c, {"DATA_CONFIG.SHIFT_COOR=[0,0,1.8]", "DATA_CONFIG.EVAL_MODE=overall",
                        "DATA_CONFIG.TEST.BOX_FILTER.FOV_FILTER=True", "DATA_CONFIG.TEST.EVAL_IN_RANGE=True"});
    validate_config(c);
    const DetectorConfig back = load_config_string(config_to_yaml(c), "round trip");
    EXPECT_EQ(back.data_config.shift_coor, (std::vector<double>{0, 0, 1.8}));
    EXPECT_EQ(back.data_config.eval_mode, "overall");
    EXPECT_TRUE(back.data_config.test.box_filter.fov_filter);
    EXPECT_TRUE(back.data_config.test.eval_in_range);

    DetectorConfig bad = tiny_sim_second();
    apply_overrides(bad, {"DATA_CONFIG.SHIFT_COOR=[0,1.6]"});
    expect_throw_contains([&] { validate_config(bad); }, "SHIFT_COOR");
    bad = tiny_sim_second();
    apply_overrides(bad, {"DATA_CONFIG.SHIFT_COOR=[0,0,1000]"});
    expect_throw_contains([&] { validate_config(bad); }, "SHIFT_COOR");
    bad = tiny_sim_second();
    apply_overrides(bad, {"DATA_CONFIG.EVAL_MODE=waymo"});
    expect_throw_contains([&] { validate_config(bad); }, "EVAL_MODE");
    bad = tiny_sim_second();
    expect_throw_contains([&] { apply_overrides(bad, {"DATA_CONFIG.TEST.BOX_FILTER.LIMIT_RANGE=1"}); }, "LIMIT_RANGE");
}

// ---------------- ignored ground truth (negative labels) ----------------
namespace {

// tiny_anchor, kTinyGrid, idx: tests/detectors/assigner_fixture.h

void add_gt(GtBoxes* g, float x, float y, int label) {
    g->boxes.insert(g->boxes.end(), {x, y, -0.25f, 2.f, 1.f, 1.5f, 0.f});
    g->labels.push_back(label);
}

}  // namespace

TEST(TargetAssignerIgnore, AnchorsAnIgnoredBoxWinsAreIgnored) {
    AnchorHeadConfig h;
    h.anchor_generator_config = {tiny_anchor("Car", 0.6, 0.3)};
    AnchorSet s = build_anchor_set(h, {"Car"}, kTinyGrid);
    AxisAlignedTargetAssigner a(h, s);
    // A Car at (1.5, 1.5) and an ignored Car at (1.5, 3.5): IoU 1 with anchors (1, 1, 0) and (3, 1, 0).
    GtBoxes g;
    add_gt(&g, 1.5f, 1.5f, 1);
    add_gt(&g, 1.5f, 3.5f, -1);
    const AnchorTargets t = a.assign(g);
    EXPECT_EQ(t.labels[idx(1, 1, 0)], 1);
    EXPECT_EQ(t.labels[idx(3, 1, 0)], -1);  // would be positive: ignored
    EXPECT_FLOAT_EQ(t.reg_weights[idx(3, 1, 0)], 0.f);
    for (int k = 0; k < 7; ++k) EXPECT_EQ(t.reg_targets[idx(3, 1, 0) * 7 + k], 0.f);
    EXPECT_EQ(t.labels[idx(3, 0, 1)], 0);   // IoU 1 / 7 with the ignored box: background, as for any box
    EXPECT_EQ(t.labels[idx(3, 0, 0)], -1);  // 1 / 3, between the thresholds: ignored anyway
    EXPECT_EQ(t.num_positives(), 1);
    int ign = 0;
    for (int32_t l : t.labels) ign += l < 0;
    // each box's 1/3 neighbours (x +- 1 m and the rotated slot: 3 each), plus the ignored box's best
    EXPECT_EQ(ign, 3 + 3 + 1);

    // The ignored box alone leaves the frame without positives; with a plain label it has one.
    GtBoxes only;
    add_gt(&only, 1.5f, 1.5f, -1);
    EXPECT_EQ(a.assign(only).num_positives(), 0);
    EXPECT_EQ(a.assign(only).labels[idx(1, 1, 0)], -1);
    only.labels = {1};
    EXPECT_EQ(a.assign(only).num_positives(), 1);

    // Forced matches of an ignored box (best IoU 0.6 < matched 0.7, a tie of two anchors) are ignored.
    AnchorHeadConfig h7;
    h7.anchor_generator_config = {tiny_anchor("Car", 0.7, 0.45)};
    AnchorSet s7 = build_anchor_set(h7, {"Car"}, kTinyGrid);
    GtBoxes tie;
    add_gt(&tie, 2.0f, 1.5f, -1);
    const AnchorTargets f = AxisAlignedTargetAssigner(h7, s7).assign(tie);
    EXPECT_EQ(f.labels[idx(1, 1, 0)], -1);
    EXPECT_EQ(f.labels[idx(1, 2, 0)], -1);
    EXPECT_EQ(f.num_positives(), 0);
    for (int64_t i = 0; i < s7.count(); ++i) {
        if (i != idx(1, 1, 0) && i != idx(1, 2, 0)) {
            EXPECT_EQ(f.labels[size_t(i)], 0) << i;
        }
    }

    // An ignored Pedestrian (-2) ignores Pedestrian anchors only; 0 and |label| > classes are errors.
    AnchorHeadConfig h2;
    h2.anchor_generator_config = {tiny_anchor("Car", 0.6, 0.45), tiny_anchor("Pedestrian", 0.5, 0.35)};
    AnchorSet s2 = build_anchor_set(h2, {"Car", "Pedestrian"}, kTinyGrid);
    AxisAlignedTargetAssigner a2(h2, s2);
    GtBoxes ped;
    add_gt(&ped, 1.5f, 1.5f, -2);
    const AnchorTargets p = a2.assign(ped);
    EXPECT_EQ(p.labels[idx(1, 1, 2, 4)], -1);
    EXPECT_EQ(p.labels[idx(1, 1, 0, 4)], 0);
    ped.labels = {0};
    EXPECT_THROW(a2.assign(ped), Error);
    ped.labels = {-3};
    EXPECT_THROW(a2.assign(ped), Error);
}

TEST(ProposalTargetLayerIgnore, RoisOnAnIgnoredBoxAreIgnored) {
    GtBoxes gt;  // a Car at x = 10 and an ignored Car at x = 30 (4 x 2 x 1.5 m, heading 0)
    gt.boxes = {10, 0, -1, 4, 2, 1.5f, 0, 30, 0, -1, 4, 2, 1.5f, 0};
    gt.labels = {1, -1};
    // IoU along x for a 4 m box shifted by d: (4 - d) / (4 + d): 0 -> 1, 2 -> 1/3, 2.5 -> 0.2308
    const Rois r = one_frame_rois({{10, 0, -1, 4, 2, 1.5f, 0},
                               {30, 0, -1, 4, 2, 1.5f, 0},
                               {32, 0, -1, 4, 2, 1.5f, 0},
                               {32.5f, 0, -1, 4, 2, 1.5f, 0}},
                              8);
    for (bool by_class : {true, false}) {
        for (const char* type : {"roi_iou", "raw_roi_iou"}) {
            ProposalTargetConfig cfg;  // CLS_BG_THRESH 0.25, CLS_FG 0.75, REG_FG 0.55
            cfg.sample_roi_by_each_class = by_class;
            cfg.cls_score_type = type;
            Rng rng(3);
            const RoiTargets t = ProposalTargetLayer(cfg).forward(r, {gt}, rng);
            int seen[4] = {0, 0, 0, 0};
            for (size_t i = 0; i < t.ious.size(); ++i) {
                const float x = t.rois.boxes[i * 7];
                const float label = t.gt_of_rois[i * 8 + 7];
                if (x == 10.f) {
                    ++seen[0];
                    EXPECT_FLOAT_EQ(t.cls_labels[i], 1.f);
                    EXPECT_EQ(t.reg_valid[i], 1);
                    EXPECT_EQ(label, 1.f);
                } else if (x == 30.f || x == 32.f) {  // IoU 1 and 1/3 >= CLS_BG_THRESH with the ignored box
                    ++seen[x == 30.f ? 1 : 2];
                    EXPECT_FLOAT_EQ(t.cls_labels[i], -1.f) << x;
                    EXPECT_EQ(t.reg_valid[i], 0) << x;
                    EXPECT_EQ(label, -1.f);
                    EXPECT_NEAR(t.ious[i], x == 30.f ? 1.f : 1.f / 3.f, 1e-5);
                } else if (x == 32.5f) {  // 0.2308 < CLS_BG_THRESH: background as for any box
                    ++seen[3];
                    EXPECT_NEAR(t.ious[i], 1.5f / 6.5f, 1e-5);
                    EXPECT_FLOAT_EQ(t.cls_labels[i], std::string(type) == "roi_iou" ? 0.f : 1.5f / 6.5f);
                    EXPECT_EQ(t.reg_valid[i], 0);
                } else {
                    EXPECT_GE(t.cls_labels[i], 0.f);  // padding rows
                }
            }
            EXPECT_EQ(seen[0], 1) << by_class << type;
            EXPECT_EQ(seen[1], 1);
            EXPECT_GE(seen[2], 1);
            EXPECT_GE(seen[3], 1);
        }
    }
    // The same frame with a plain label: the ROI on it is an ordinary foreground ROI.
    gt.labels = {1, 1};
    Rng rng(3);
    const RoiTargets t = ProposalTargetLayer(ProposalTargetConfig{}).forward(r, {gt}, rng);
    for (size_t i = 0; i < t.ious.size(); ++i) {
        if (t.rois.boxes[i * 7] == 30.f) {
            EXPECT_FLOAT_EQ(t.cls_labels[i], 1.f);
        }
    }
}
