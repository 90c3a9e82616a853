// SECOND-IoU's ROI pieces: BEV grid pooling against a direct affine_grid + grid_sample computation
// and an exact axis-aligned case, the proposal layer (NMS, padding, labels), the ProposalTargetLayer
// on hand-made ROIs (fg / hard / easy counts, labels, canonical GT, seeding), SECONDHead's
// parameter count and names, post-processing, and a tiny SECONDNetIoU training run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "../test_util.h"
#include "detectors/config/config.h"
#include "detectors/datasets/processor/data_processor.h"
#include "detectors/model_utils/post_processing.h"
#include "detectors/roi_heads/roi_grid_pool.h"
#include "detectors/roi_heads/second_head.h"
#include "detectors/second_net_iou.h"
#include "nn/optim/optimizer.h"
#include "nn/param_store.h"
#include "tests/detectors/assigner_fixture.h"
#include "tests/detectors/sim_fixture.h"

using namespace lsf;
using namespace lsf::det;
using lsf::det::test::one_frame_rois;

namespace {

// torch affine_grid(align_corners=True) + grid_sample(bilinear, zeros, align_corners=True), written
// from the PyTorch definitions: theta from ST3D's roi_grid_pool, normalised coordinates in [-1, 1].
double grid_sample_ref(const float* f, int H, int W, const float* box, const sparse::GridInfo& g, int G, int i,
                       int j) {
    const double s = g.voxel_size[0] * g.bev_stride, ox = g.point_cloud_range[0], oy = g.point_cloud_range[1];
    const double x1 = (box[0] - box[3] / 2 - ox) / s, x2 = (box[0] + box[3] / 2 - ox) / s;
    const double y1 = (box[1] - box[4] / 2 - oy) / s, y2 = (box[1] + box[4] / 2 - oy) / s;
    const double ca = std::cos(box[6]), sa = std::sin(box[6]);
    const double th[6] = {(x2 - x1) / (W - 1) * ca, (x2 - x1) / (W - 1) * -sa, (x1 + x2 - W + 1) / (W - 1),
                          (y2 - y1) / (H - 1) * sa, (y2 - y1) / (H - 1) * ca, (y1 + y2 - H + 1) / (H - 1)};
    const double u = -1 + 2.0 * j / (G - 1), v = -1 + 2.0 * i / (G - 1);
    const double xn = th[0] * u + th[1] * v + th[2], yn = th[3] * u + th[4] * v + th[5];
    const double x = (xn + 1) / 2 * (W - 1), y = (yn + 1) / 2 * (H - 1);
    const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
    double acc = 0;
    for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx) {
            const int xx = x0 + dx, yy = y0 + dy;
            if (xx < 0 || xx >= W || yy < 0 || yy >= H) continue;
            acc += (dx ? x - x0 : 1 - (x - x0)) * (dy ? y - y0 : 1 - (y - y0)) * f[yy * W + xx];
        }
    return acc;
}

}  // namespace

TEST(RoiGridPool, MatchesAffineGridSample) {
    const int C = 3, H = 10, W = 12, G = 7;
    Tensor f = lsf::test::randn({1, C, H, W}, 3, DType::f32);
    const sparse::GridInfo g = sparse::make_grid_info({0, -4, -3, 9.6, 4, 1}, {0.1, 0.1, 0.1}, 8);  // 0.8 m pixels
    Rois r = one_frame_rois({{4.0f, 0.3f, -1.f, 3.9f, 1.6f, 1.5f, 0.7f},    // rotated, inside
                             {0.2f, -3.9f, -1.f, 4.5f, 2.0f, 1.5f, -2.1f},  // across the corner: zeros outside
                             {30.f, 30.f, 0.f, 1.f, 1.f, 1.f, 0.f}},       // fully outside: all zero
                            4);
    Tensor out = bev_roi_grid_pool(f, r, g, G);
    ASSERT_EQ(out.shape(), (Shape{4, C, G, G}));
    const float* o = out.data<float>();
    double max_err = 0;
    for (int roi = 0; roi < 3; ++roi)
        for (int c = 0; c < C; ++c)
            for (int i = 0; i < G; ++i)
                for (int j = 0; j < G; ++j) {
                    const double ref = grid_sample_ref(f.data<float>() + c * H * W, H, W, r.box(0, roi), g, G, i, j);
                    max_err = std::max(max_err, std::abs(ref - o[((roi * C + c) * G + i) * G + j]));
                }
    EXPECT_LT(max_err, 1e-5);
    for (int k = 0; k < C * G * G; ++k) EXPECT_EQ(o[2 * C * G * G + k], 0.f);
}

TEST(RoiGridPool, AxisAlignedBoxSamplesPixelsExactly) {
    const int H = 10, W = 12, G = 7;
    std::vector<float> v(size_t(H * W));
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) v[size_t(y * W + x)] = float(x + 100 * y);
    Tensor f = Tensor::from_vector<float>(v, {1, 1, H, W});
    const sparse::GridInfo g = sparse::make_grid_info({0, 0, 0, 12, 10, 1}, {0.125, 0.125, 0.125}, 8);  // 1 m pixels
    // x1 = 2, x2 = 8, y1 = 1, y2 = 7: the 7 x 7 samples land on pixel centres (2..8, 1..7)
    Rois r = one_frame_rois({{5.f, 4.f, 0.f, 6.f, 6.f, 1.f, 0.f}}, 1);
    Tensor out = bev_roi_grid_pool(f, r, g, G);
    for (int i = 0; i < G; ++i)
        for (int j = 0; j < G; ++j) EXPECT_FLOAT_EQ(out.data<float>()[i * G + j], float(2 + j + 100 * (1 + i)));
}

TEST(ProposalLayer, NmsPadsAndLabels) {
    PredictedBoxes p;
    p.batch = 1;
    p.num_anchors = 3;
    p.num_class = 2;
    p.cls_logits = {0.5f, 2.0f, /**/ 1.0f, -1.0f, /**/ 3.0f, 0.0f};
    p.boxes = {10, 0, -1, 3.9f, 1.6f, 1.5f, 0, /**/ 10.1f, 0, -1, 3.9f, 1.6f, 1.5f, 0, /**/ 20, 5, -1, 3.9f, 1.6f, 1.5f, 0};
    NmsSectionConfig n;
    n.nms_thresh = 0.7;
    n.nms_pre_maxsize = 100;
    n.nms_post_maxsize = 4;
    Rois r = proposal_layer(p, n);
    ASSERT_EQ(r.count, std::vector<int64_t>{2});  // box 1 overlaps box 0 (IoU 0.95) and scores lower
    EXPECT_EQ(r.num_rois, 4);
    EXPECT_FLOAT_EQ(r.scores[0], 3.0f);  // box 2, class 1
    EXPECT_EQ(r.labels[0], 1);
    EXPECT_FLOAT_EQ(r.box(0, 0)[0], 20.f);
    EXPECT_FLOAT_EQ(r.scores[1], 2.0f);  // box 0, class 2 (raw max logit)
    EXPECT_EQ(r.labels[1], 2);
    EXPECT_FLOAT_EQ(r.box(0, 2)[3], 0.f);  // padding
    EXPECT_EQ(r.labels[3], 1);
}

TEST(ProposalTargetLayer, SamplesFgHardEasyAndLabels) {
    ProposalTargetConfig cfg;  // 128 ROIs, FG 0.5, thresholds of docs/detectors.md, roi_iou labels
    ProposalTargetLayer layer(cfg);
    GtBoxes gt;
    gt.boxes = {10, 0, -1, 4, 2, 1.5f, 0.3f};
    gt.labels = {1};
    // 3 fg (exact, shifted 0.2 m, flipped heading), 2 hard bg (shifted 2 m, 2.5 m), padding (easy)
    Rois r = one_frame_rois({{10, 0, -1, 4, 2, 1.5f, 0.3f},
                             {10.2f, 0, -1, 4, 2, 1.5f, 0.3f},
                             {10, 0, -1, 4, 2, 1.5f, 0.3f + float(M_PI)},
                             {12, 0, -1, 4, 2, 1.5f, 0.3f},
                             {12.5f, 0, -1, 4, 2, 1.5f, 0.3f}},
                            20);
    Rng rng(11);
    RoiTargets t = layer.forward(r, {gt}, rng);
    ASSERT_EQ(t.ious.size(), 128u);
    int fg = 0, hard = 0, easy = 0;
    for (float v : t.ious) fg += v >= 0.55f, hard += v >= 0.1f && v < 0.55f, easy += v < 0.1f;
    EXPECT_EQ(fg, 3);                    // all fg, no replacement
    EXPECT_EQ(hard, 2);                  // min(int(0.8 * 125), #hard = 2)
    EXPECT_EQ(easy, 123);
    for (size_t i = 0; i < 128; ++i) {
        const float v = t.ious[i];
        const float want = v > 0.75f ? 1.f : v < 0.25f ? 0.f : (v - 0.25f) / 0.5f;
        EXPECT_NEAR(t.cls_labels[i], want, 1e-6);
        EXPECT_EQ(t.reg_valid[i], v > 0.55f);
    }
    // the first three rows are the fg ROIs (in a seeded random order); their canonical GT
    for (int i = 0; i < 3; ++i) {
        const float* c = &t.gt_canonical[size_t(i) * 7];
        EXPECT_NEAR(std::abs(c[6]), 0.f, 1e-5) << i;  // flipped heading folds back to 0
        EXPECT_NEAR(c[3], 4.f, 1e-6);
        EXPECT_FLOAT_EQ(t.gt_of_rois[size_t(i) * 8 + 7], 1.f);
    }
    Rng rng2(11);
    RoiTargets t2 = layer.forward(r, {gt}, rng2);
    EXPECT_EQ(t2.rois.boxes, t.rois.boxes);  // seeded

    // many hard candidates: int(0.8 * 125) = 100 hard, 25 easy (with replacement)
    std::vector<std::vector<float>> many = {{10, 0, -1, 4, 2, 1.5f, 0.3f}};
    for (int i = 0; i < 200; ++i) many.push_back({12, 0, -1, 4, 2, 1.5f, 0.3f});
    Rng rng5(5);
    RoiTargets m = layer.forward(one_frame_rois(many, 220), {gt}, rng5);
    int m_fg = 0, m_hard = 0, m_easy = 0;
    for (float v : m.ious) m_fg += v >= 0.55f, m_hard += v >= 0.1f && v < 0.55f, m_easy += v < 0.1f;
    EXPECT_EQ(m_fg, 1);
    EXPECT_EQ(m_hard, 101);  // int(0.8 * 127) = 101
    EXPECT_EQ(m_easy, 26);
    // no GT at all: only easy bg, 128 drawn with replacement, zero GT rows
    Rng rng3(1);
    RoiTargets e = layer.forward(r, {GtBoxes{}}, rng3);
    for (float v : e.ious) EXPECT_EQ(v, 0.f);
    for (float v : e.gt_of_rois) EXPECT_EQ(v, 0.f);
    // only fg: 128 fg drawn with replacement
    Rois all_fg = one_frame_rois({{10, 0, -1, 4, 2, 1.5f, 0.3f}}, 1);
    Rng rng4(2);
    RoiTargets f = layer.forward(all_fg, {gt}, rng4);
    EXPECT_EQ(f.ious.size(), 128u);
    for (float v : f.ious) EXPECT_NEAR(v, 1.f, 1e-6);
}

TEST(SecondHead, KittiParameterCountAndNames) {
    RoiHeadConfig cfg;  // second_iou.yaml values
    Rng rng(0);
    SECONDHead head(cfg, sparse::make_grid_info({0, -40, -3, 70.4, 40, 1}, {0.05, 0.05, 0.1}, 8), rng);
    EXPECT_EQ(head.num_parameters(), 6621441);  // docs/detectors.md
    std::vector<std::string> names;
    for (const auto& t : head.state_dict()) names.push_back(t.name);
    EXPECT_EQ(names.front(), "shared_fc_layer.0.weight");
    EXPECT_EQ(head.state_dict().front().tensor.shape(), (Shape{256, 25088, 1}));
    for (const char* k : {"shared_fc_layer.4.weight", "iou_layers.4.weight", "iou_layers.7.weight", "iou_layers.7.bias"})
        EXPECT_NE(std::find(names.begin(), names.end(), k), names.end()) << k;
}

TEST(PostProcessing, ThresholdNmsAndRoiLabels) {
    const std::vector<float> boxes = {0, 0, 0, 4, 2, 1.5f, 0, /**/ 0.1f, 0, 0, 4, 2, 1.5f, 0, /**/ 10, 0, 0, 4, 2, 1.5f, 0,
                                      /**/ 20, 0, 0, 4, 2, 1.5f, 0};
    const std::vector<float> logits = {2.0f, 1.0f, 0.5f, -3.0f};  // sigmoid: 0.88, 0.73, 0.62, 0.047
    const std::vector<int> labels = {1, 1, 2, 1};
    FramePredictions f;
    f.cls = logits.data();
    f.boxes = boxes.data();
    f.num_boxes = 4;
    f.labels = labels.data();
    PostProcessingConfig cfg;  // SCORE_THRESH 0.1, NMS 0.01
    Detections d = post_process(f, cfg);
    ASSERT_EQ(d.scores.size(), 2u);  // box 1 suppressed by box 0, box 3 below the threshold
    EXPECT_NEAR(d.scores[0], 1 / (1 + std::exp(-2.0)), 1e-6);
    EXPECT_EQ(d.labels[1], 2);
    EXPECT_DOUBLE_EQ(d.boxes[1].x, 10.0);
}

TEST(SecondNetIoU, TinyTrainingRunsAndScoresRois) {
    DetectorConfig c = load_config(std::string(LSF_SOURCE_DIR) + "/data/cfgs/sim/second_iou_tiny.yaml");
    apply_overrides(c, {"MODEL.ROI_HEAD.TARGET_CONFIG.ROI_PER_IMAGE=32", "MODEL.ROI_HEAD.NMS_CONFIG.TRAIN.NMS_POST_MAXSIZE=64"});
    Rng rng(4);
    SECONDNetIoU net(c, rng);
    EXPECT_EQ(net.type_name(), "SECONDNetIoU");
    bool has = false;
    for (const auto& t : net.state_dict()) has |= t.name == "roi_head.shared_fc_layer.0.weight";
    EXPECT_TRUE(has);
    FrameData f = det::test::one_car_frame(c, true);
    nn::ParamStore store(net);
    nn::Adam adam(store, 0.003, 0.9, 0.99);
    std::vector<double> rcnn;
    for (int step = 0; step < 4; ++step) {
        adam.zero_grad();
        const std::vector<GtBoxes> gts = {f.gt};
        SECONDNetIoUOutput o = net.forward_iou({&f.voxels}, &gts);
        ASSERT_EQ(o.roi.rcnn_iou.shape(), (Shape{32, 1}));
        SECONDNetIoULoss l = net.loss(o, {f.gt});
        ASSERT_TRUE(std::isfinite(l.total.item()));
        EXPECT_NEAR(l.total.item(), l.rpn.total.item() + l.rcnn_iou.item(), 1e-5);
        rcnn.push_back(l.rcnn_iou.item());
        backward(l.total);
        adam.step();
    }
    EXPECT_GT(rcnn.front(), 0.0);
    net.eval();
    SECONDNetIoUOutput o = net.forward_iou({&f.voxels}, nullptr);
    EXPECT_EQ(o.proposals.num_rois, 100);  // TEST NMS_POST_MAXSIZE
    std::vector<Detections> d = net.post_processing(o);
    ASSERT_EQ(d.size(), 1u);
    EXPECT_LE(int64_t(d[0].boxes.size()), o.proposals.count[0]);
}
