// Tests of the dense part: anchor count and layout (KITTI configs), AxisAlignedTargetAssigner on
// hand-made cases (positives, ignores, forced ties, classes), the RPN loss against values computed
// by hand from OpenPCDet's formulas, sin_difference against add_sin_difference, a float64 gradient
// check of the whole loss, parameter counts and state_dict names of BaseBEVBackbone /
// AnchorHeadSingle, box decoding, and a small forward/backward that must lower the loss.
#include <gtest/gtest.h>

#include <cmath>

#include "../test_util.h"
#include "detectors/backbones_2d/base_bev_backbone.h"
#include "detectors/config/config.h"
#include "detectors/config/grid_info.h"
#include "tests/detectors/assigner_fixture.h"
#include "detectors/dense_heads/anchor_head_single.h"
#include "detectors/model_utils/angle_ops.h"

using namespace lsf;
using namespace lsf::det;
using lsf::det::test::idx;
using lsf::det::test::kTinyGrid;
using lsf::det::test::tiny_anchor;

namespace {

const std::string kCfgs = std::string(LSF_SOURCE_DIR) + "/data/cfgs/";

// tiny_anchor, kTinyGrid, idx: tests/detectors/assigner_fixture.h

GtBoxes one_gt(float x, float y, float yaw = 0.f, int label = 1) {
    GtBoxes g;
    g.boxes = {x, y, -0.25f, 2.f, 1.f, 1.5f, yaw};
    g.labels = {label};
    return g;
}

}  // namespace

TEST(Anchors, KittiCountAndLayout) {
    DetectorConfig c = load_config(kCfgs + "kitti_models/second.yaml");
    AnchorSet s = build_anchor_set(c.model.dense_head, c.class_names, grid_info(c));
    EXPECT_EQ(s.nx, 176);
    EXPECT_EQ(s.ny, 200);
    EXPECT_EQ(s.num_anchors_per_location, 6);
    EXPECT_EQ(s.count(), 200 * 176 * 6);
    EXPECT_EQ(s.slot_class, (std::vector<int>{0, 0, 1, 1, 2, 2}));
    const float* a0 = s.anchor(0);  // Car, rotation 0, at the range corner
    EXPECT_FLOAT_EQ(a0[0], 0.f);
    EXPECT_FLOAT_EQ(a0[1], -40.f);
    EXPECT_NEAR(a0[2], -1.0f, 1e-6);  // bottom -1.78 + 1.56 / 2
    EXPECT_FLOAT_EQ(a0[3], 3.9f);
    EXPECT_FLOAT_EQ(s.anchor(1)[6], 1.57f);
    EXPECT_FLOAT_EQ(s.anchor(2)[3], 0.8f);          // Pedestrian slot
    EXPECT_NEAR(s.anchor(2)[2], -0.6 + 1.73 / 2, 1e-6);
    EXPECT_FLOAT_EQ(s.anchor(4)[3], 1.76f);         // Cyclist slot
    EXPECT_NEAR(s.anchor(6)[0], 70.4 / 175, 1e-5);  // next x: step 0.4023 (end points included)
    EXPECT_NEAR(s.anchor(176 * 6)[1], -40 + 80.0 / 199, 1e-5);
    const float* last = s.anchor(s.count() - 1);
    EXPECT_NEAR(last[0], 70.4, 1e-4);
    EXPECT_NEAR(last[1], 40.0, 1e-4);

    DetectorConfig car = load_config(kCfgs + "kitti_models/second_iou.yaml");
    car.class_names = {"Car"};
    car.model.dense_head.anchor_generator_config.resize(1);
    EXPECT_EQ(build_anchor_set(car.model.dense_head, car.class_names, grid_info(car)).count(), 70400);
}

TEST(TargetAssigner, PositiveIgnoredAndBackground) {
    AnchorHeadConfig h;
    h.anchor_generator_config = {tiny_anchor("Car", 0.6, 0.3)};
    AnchorSet s = build_anchor_set(h, {"Car"}, kTinyGrid);
    ASSERT_EQ(s.count(), 32);
    AxisAlignedTargetAssigner assigner(h, s);
    AnchorTargets t = assigner.assign(one_gt(1.5f, 1.5f, 0.3f));
    EXPECT_EQ(t.labels[idx(1, 1, 0)], 1);   // IoU 1
    EXPECT_EQ(t.labels[idx(1, 1, 1)], -1);  // rotated: nearest-BEV swap, 1 / 3
    EXPECT_EQ(t.labels[idx(1, 0, 0)], -1);  // shifted 1 m along x: 1 / 3
    EXPECT_EQ(t.labels[idx(1, 2, 0)], -1);
    EXPECT_EQ(t.labels[idx(1, 0, 1)], 0);   // 1 / 7 < 0.3
    EXPECT_EQ(t.labels[idx(0, 1, 0)], 0);   // touching edges: 0
    int pos = 0, ign = 0;
    for (int32_t l : t.labels) pos += l > 0, ign += l < 0;
    EXPECT_EQ(pos, 1);
    EXPECT_EQ(ign, 3);
    const float* r = t.reg_targets.data() + idx(1, 1, 0) * 7;
    for (int k = 0; k < 6; ++k) EXPECT_NEAR(r[k], 0.f, 1e-6) << k;
    EXPECT_NEAR(r[6], 0.3f, 1e-6);  // heading residual
    EXPECT_FLOAT_EQ(t.reg_weights[idx(1, 1, 0)], 1.f);
    EXPECT_FLOAT_EQ(t.reg_weights[idx(1, 0, 0)], 0.f);
}

TEST(TargetAssigner, ForcedMatchesIncludeTies) {
    AnchorHeadConfig h;
    h.anchor_generator_config = {tiny_anchor("Car", 0.7, 0.45)};
    AnchorSet s = build_anchor_set(h, {"Car"}, kTinyGrid);
    AnchorTargets t = AxisAlignedTargetAssigner(h, s).assign(one_gt(2.0f, 1.5f));
    // both neighbours have IoU 1.5 / 2.5 = 0.6 < matched, equal to the GT's best: both forced
    EXPECT_EQ(t.labels[idx(1, 1, 0)], 1);
    EXPECT_EQ(t.labels[idx(1, 2, 0)], 1);
    EXPECT_EQ(t.num_positives(), 2);
    for (int64_t i = 0; i < s.count(); ++i)
        if (i != idx(1, 1, 0) && i != idx(1, 2, 0)) {
            EXPECT_EQ(t.labels[size_t(i)], 0) << i;
        }
    const double d = std::sqrt(2.0 * 2.0 + 1.0);  // anchor diagonal
    EXPECT_NEAR(t.reg_targets[idx(1, 1, 0) * 7 + 0], 0.5 / d, 1e-6);
    EXPECT_NEAR(t.reg_targets[idx(1, 2, 0) * 7 + 0], -0.5 / d, 1e-6);
}

TEST(TargetAssigner, NoGtAndPerClass) {
    AnchorHeadConfig h;
    h.anchor_generator_config = {tiny_anchor("Car", 0.6, 0.45), tiny_anchor("Pedestrian", 0.5, 0.35)};
    AnchorSet s = build_anchor_set(h, {"Car", "Pedestrian"}, kTinyGrid);
    ASSERT_EQ(s.num_anchors_per_location, 4);
    EXPECT_EQ(s.slot_class, (std::vector<int>{0, 0, 1, 1}));
    AxisAlignedTargetAssigner a(h, s);
    AnchorTargets empty = a.assign(GtBoxes{});
    EXPECT_EQ(empty.num_positives(), 0);
    for (int32_t l : empty.labels) EXPECT_EQ(l, 0);
    AnchorTargets t = a.assign(one_gt(1.5f, 1.5f, 0.f, 2));  // a Pedestrian
    EXPECT_EQ(t.labels[idx(1, 1, 2, 4)], 2);
    EXPECT_EQ(t.labels[idx(1, 1, 0, 4)], 0);  // Car anchors never match a Pedestrian
    EXPECT_EQ(t.num_positives(), 1);
    EXPECT_THROW(a.assign(one_gt(1.5f, 1.5f, 0.f, 3)), Error);  // label out of range
}

namespace {

// The tiny head (4 x 4, A = 2, C = 1) on a 1-channel input; returns hand-made outputs.
struct LossCase {
    AnchorHeadConfig cfg;
    std::unique_ptr<AnchorHeadSingle> head;
    AnchorTargets t;
    std::vector<double> cls, box, dir;  // (32), (32, 7), (32, 2)
};
LossCase make_loss_case() {
    LossCase c;
    c.cfg.anchor_generator_config = {tiny_anchor("Car", 0.6, 0.45)};
    Rng rng(1);
    c.head = std::make_unique<AnchorHeadSingle>(c.cfg, std::vector<std::string>{"Car"}, 1, kTinyGrid, rng);
    const int N = 32;
    c.t.labels.assign(N, 0);
    c.t.labels[0] = 1;
    c.t.labels[1] = -1;
    c.t.reg_targets.assign(N * 7, 0.f);
    const float tgt[7] = {0.1f, -0.2f, 0.05f, 0.3f, 0.f, 0.f, 0.5f};
    std::copy(tgt, tgt + 7, c.t.reg_targets.begin());
    c.t.reg_weights.assign(N, 0.f);
    c.t.reg_weights[0] = 1.f;
    c.cls.assign(N, 0.0);
    c.cls[0] = 1.0;
    c.box.assign(N * 7, 0.0);
    c.box[6] = 0.2;
    c.dir.assign(N * 2, 0.0);
    c.dir[0] = 0.5;
    c.dir[1] = -0.5;
    return c;
}
DenseHeadOutput as_output(const LossCase& c, DType dt) {
    DenseHeadOutput o;
    o.cls_preds = Tensor::from_vector<double>(c.cls, {1, 32, 1}).to(dt);
    o.box_preds = Tensor::from_vector<double>(c.box, {1, 32, 7}).to(dt);
    o.dir_cls_preds = Tensor::from_vector<double>(c.dir, {1, 32, 2}).to(dt);
    return o;
}
double smooth_l1_ref(double d, double beta) {
    d = std::abs(d);
    return d < beta ? 0.5 * d * d / beta : d - 0.5 * beta;
}

}  // namespace

TEST(AnchorHeadLoss, HandComputedValues) {
    LossCase c = make_loss_case();
    RpnLoss l = c.head->loss(as_output(c, DType::f32), {c.t});
    // cls: one positive (logit 1), 30 negatives (logit 0), one ignored; / #pos = 1
    const double p = 1 / (1 + std::exp(-1.0));
    const double pos = 0.25 * (1 - p) * (1 - p) * std::log(1 + std::exp(-1.0));
    const double neg = 0.75 * 0.25 * std::log(2.0);  // alpha 0.75, p_t^2 = 0.25, BCE ln 2
    EXPECT_NEAR(l.cls.item(), pos + 30 * neg, 1e-5);
    // loc: smooth-L1 (beta 1/9) of pred - target, heading as sin(0.2 - 0.5); weight 2
    const double b = 1.0 / 9.0;
    const double loc = smooth_l1_ref(-0.1, b) + smooth_l1_ref(0.2, b) + smooth_l1_ref(-0.05, b) +
                       smooth_l1_ref(-0.3, b) + smooth_l1_ref(std::sin(0.2 - 0.5), b);
    EXPECT_NEAR(l.loc.item(), 2.0 * loc, 1e-5);
    // dir: target bin of heading 0.5 (+ anchor 0) is 1; CE of logits (0.5, -0.5) at 1; weight 0.2
    EXPECT_NEAR(l.dir.item(), 0.2 * std::log(1 + std::exp(1.0)), 1e-5);
    EXPECT_NEAR(l.total.item(), l.cls.item() + l.loc.item() + l.dir.item(), 1e-6);
}

TEST(AnchorHeadLoss, NoPositivesNormalisesByOne) {
    LossCase c = make_loss_case();
    c.t.labels[0] = 0;
    RpnLoss l = c.head->loss(as_output(c, DType::f32), {c.t});
    const double p = 1 / (1 + std::exp(-1.0));  // anchor 0 is now a negative with logit 1
    const double neg0 = 0.75 * p * p * std::log(1 + std::exp(1.0));
    EXPECT_NEAR(l.cls.item(), neg0 + 30 * 0.75 * 0.25 * std::log(2.0), 1e-5);
    EXPECT_EQ(l.loc.item(), 0.0);
    EXPECT_EQ(l.dir.item(), 0.0);
}

TEST(AngleOps, SinDifferenceIsAddSinDifference) {
    const Tensor a = lsf::test::randn({3, 4}, 7, DType::f64, 2.0), b = lsf::test::randn({3, 4}, 8, DType::f64, 2.0);
    const Tensor d = sin_difference(a, b);
    for (int64_t i = 0; i < a.numel(); ++i) {
        const double p = a.data<double>()[i], t = b.data<double>()[i];
        EXPECT_NEAR(d.data<double>()[i], std::sin(p) * std::cos(t) - std::cos(p) * std::sin(t), 1e-14) << i;
    }
}

TEST(AnchorHeadLoss, GradientMatchesFiniteDifferences) {
    LossCase c = make_loss_case();
    c.t.labels[5] = 1;  // a second positive
    std::vector<double> tg = {0.3, 0.1, -0.2, 0.05, 0.1, -0.1, -0.4};
    std::copy(tg.begin(), tg.end(), c.t.reg_targets.begin() + 5 * 7);
    const Tensor cls = lsf::test::randn({1, 32, 1}, 11, DType::f64, 0.5);
    const Tensor box = lsf::test::randn({1, 32, 7}, 12, DType::f64, 0.5);
    const Tensor dir = lsf::test::randn({1, 32, 2}, 13, DType::f64, 0.5);
    lsf::test::gradcheck("rpn_loss", [&](const std::vector<Tensor>& v) {
        DenseHeadOutput o{v[0], v[1], v[2]};
        return c.head->loss(o, {c.t}).total;
    }, {cls, box, dir}, 1e-6, 1e-5);
}

TEST(AnchorHead, ParameterCountsAndNames) {
    DetectorConfig c = load_config(kCfgs + "kitti_models/second.yaml");
    Rng rng(0);
    BaseBEVBackbone bev(c.model.backbone_2d, 256, rng);
    EXPECT_EQ(bev.num_parameters(), 4576768);  // docs/detectors.md
    EXPECT_EQ(bev.num_bev_features(), 512);
    const auto sd = bev.state_dict();
    EXPECT_EQ(sd.front().name, "blocks.0.1.weight");  // ZeroPad2d is index 0
    bool has_deblock = false;
    for (const auto& t : sd) has_deblock |= t.name == "deblocks.1.0.weight" && t.tensor.shape() == Shape{256, 256, 2, 2};
    EXPECT_TRUE(has_deblock);
    AnchorHeadSingle head3(c.model.dense_head, c.class_names, 512, grid_info(c), rng);
    EXPECT_EQ(head3.num_parameters(), 36936);
    AnchorHeadConfig car = c.model.dense_head;
    car.anchor_generator_config.resize(1);
    AnchorHeadSingle head1(car, {"Car"}, 512, grid_info(c), rng);
    EXPECT_EQ(head1.num_parameters(), 10260);
    std::vector<std::string> names;
    for (const auto& t : head1.state_dict()) names.push_back(t.name);
    EXPECT_EQ(names, (std::vector<std::string>{"conv_cls.weight", "conv_cls.bias", "conv_box.weight", "conv_box.bias",
                                               "conv_dir_cls.weight", "conv_dir_cls.bias"}));
    EXPECT_NEAR(head1.state_dict()[1].tensor.to_vector<float>()[0], -4.59512, 1e-4);  // prior 0.01
}

TEST(AnchorHead, ZeroCodesDecodeToAnchors) {
    LossCase c = make_loss_case();
    DenseHeadOutput o = as_output(c, DType::f32);
    o.box_preds.fill(0.0);
    PredictedBoxes p = c.head->predict_boxes(o);
    ASSERT_EQ(p.boxes.size(), 32u * 7);
    // anchor 0 (heading 0): dir logits (0.5, -0.5) pick bin 0 -> heading limit_period(-0.785, 0, pi) + 0.785 = pi
    EXPECT_NEAR(p.boxes[0], c.head->anchors().anchor(0)[0], 1e-6);
    EXPECT_NEAR(p.boxes[3], 2.0, 1e-6);
    EXPECT_NEAR(p.boxes[6], M_PI, 1e-5);
    // anchor 2 (heading 0, dir logits 0 0 -> bin 0 as the first max)
    EXPECT_NEAR(p.boxes[2 * 7 + 6], M_PI, 1e-5);
    EXPECT_NEAR(p.boxes[3 * 7 + 6], 1.57, 1e-5);  // heading 1.57 stays in bin 0's half-turn
}

// predict_boxes_above keeps exactly the rows of predict_boxes whose best class probability reaches
// the threshold, in anchor order, with the same decoded boxes, for every frame.
TEST(AnchorHead, BoxesAboveAScoreAreTheRowsOfAllBoxes) {
    LossCase c = make_loss_case();
    const DenseHeadOutput o = as_output(c, DType::f32);
    const PredictedBoxes all = c.head->predict_boxes(o);
    const int64_t C = all.num_class;
    bool strict_subset = false;  // some threshold keeps some rows and drops others
    for (const double thresh : {0.0, 0.3, 0.5, 0.7}) {
        for (int64_t b = 0; b < all.batch; ++b) {
            const PredictedBoxes p = c.head->predict_boxes_above(o, b, thresh);
            std::vector<int64_t> want;
            for (int64_t n = 0; n < all.num_anchors; ++n) {
                const float* l = all.cls_logits.data() + (b * all.num_anchors + n) * C;
                if (1 / (1 + std::exp(-double(*std::max_element(l, l + C))))  >= thresh) want.push_back(n);
            }
            EXPECT_EQ(p.anchor_index, want) << "threshold " << thresh << ", frame " << b;
            strict_subset = strict_subset || (!want.empty() && int64_t(want.size()) < all.num_anchors);
            ASSERT_EQ(p.num_anchors, int64_t(p.anchor_index.size()));
            ASSERT_EQ(p.boxes.size(), size_t(p.num_anchors) * 7);
            for (int64_t r = 0; r < p.num_anchors; ++r) {
                const int64_t n = p.anchor_index[size_t(r)];
                for (int k = 0; k < 7; ++k)
                    EXPECT_NEAR(p.boxes[size_t(r * 7 + k)], all.boxes[size_t((b * all.num_anchors + n) * 7 + k)], 1e-5);
                for (int64_t k = 0; k < C; ++k)
                    EXPECT_EQ(p.cls_logits[size_t(r * C + k)], all.cls_logits[size_t((b * all.num_anchors + n) * C + k)]);
            }
        }
    }
    EXPECT_TRUE(strict_subset) << "the case's logits do not exercise the selection";
    EXPECT_EQ(c.head->predict_boxes_above(o, 0, 0.0).num_anchors, all.num_anchors);
}

TEST(AnchorHead, TinyForwardBackwardLowersTheLoss) {
    BaseBEVBackboneConfig bc;
    bc.layer_nums = {1, 1};
    bc.num_filters = {8, 16};
    bc.num_upsample_filters = {8, 8};
    AnchorHeadConfig hc;
    AnchorGeneratorConfig a = tiny_anchor("Car", 0.6, 0.45);
    a.anchor_sizes = {{3.9, 1.6, 1.56}};
    a.align_center = false;
    a.feature_map_stride = 8;
    hc.anchor_generator_config = {a};
    // 64 x 64 voxels -> an 8 x 8 map
    const sparse::GridInfo grid = sparse::make_grid_info({0, -3.2, -3, 6.4, 3.2, 1}, {0.1, 0.1, 0.1}, 8);
    Rng rng(3);
    BaseBEVBackbone bev(bc, 4, rng);
    AnchorHeadSingle head(hc, {"Car"}, bev.num_bev_features(), grid, rng);
    const Tensor x = lsf::test::randn({2, 4, 8, 8}, 5, DType::f32);
    GtBoxes g;
    g.boxes = {3.2f, 0.f, -1.f, 3.9f, 1.6f, 1.56f, 0.2f};
    g.labels = {1};
    const std::vector<AnchorTargets> t = head.assign_targets({g, GtBoxes{}});
    EXPECT_GE(t[0].num_positives(), 1);
    std::vector<double> losses;
    for (int step = 0; step < 6; ++step) {
        bev.zero_grad();
        head.zero_grad();
        DenseHeadOutput o = head.forward(bev.forward(x).spatial_features_2d);
        ASSERT_EQ(o.cls_preds.shape(), (Shape{2, 128, 1}));
        RpnLoss l = head.loss(o, t);
        losses.push_back(l.total.item());
        ASSERT_TRUE(std::isfinite(losses.back()));
        backward(l.total);
        for (nn::Module* m : {(nn::Module*)&bev, (nn::Module*)&head})
            for (auto& p : m->named_parameters()) {
                ASSERT_TRUE(p.tensor.grad().defined()) << p.name;
                Tensor step_t = p.tensor.grad().clone();
                mul_scalar_(step_t, -0.05);
                add_(p.tensor, step_t);
            }
    }
    EXPECT_LT(losses.back(), 0.8 * losses.front()) << losses.front() << " -> " << losses.back();
}
