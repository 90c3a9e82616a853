// PVRCNNHead (PV-RCNN's second stage, OpenPCDet pvrcnn_head.py): RoI-grid point placement on
// hand-made rotated boxes, the parameter count and names of pv_rcnn.yaml's head, the ROI_HEAD config
// chosen by NAME (strict keys per head), float64 finite differences of the grid pooling + shared FC
// and of the corner loss, hand values of the corner loss and of the box decoding, the losses at exact
// targets, chunked == unchunked pooling bit for bit, and thread-count independence.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>

#include "../test_util.h"
#include "detectors/config/config.h"
#include "detectors/roi_heads/pvrcnn_head.h"
#include "detectors/roi_heads/second_head.h"
#include "lib/geometry/anchors.h"
#include "lib/ops/ops.h"
#include "nn/optim/optimizer.h"
#include "nn/param_store.h"

using namespace lsf;
using namespace lsf::det;

namespace {

const std::string kData = std::string(LSF_SOURCE_DIR) + "/data";

// OpenPCDet tools/cfgs/kitti_models/pv_rcnn.yaml, MODEL.ROI_HEAD.
const char* kPvRcnnRoiHead = R"(
    ROI_HEAD:
        NAME: PVRCNNHead
        CLASS_AGNOSTIC: True
        SHARED_FC: [256, 256]
        CLS_FC: [256, 256]
        REG_FC: [256, 256]
        DP_RATIO: 0.3
        NMS_CONFIG:
            TRAIN: {NMS_TYPE: nms_gpu, MULTI_CLASSES_NMS: False, NMS_PRE_MAXSIZE: 9000, NMS_POST_MAXSIZE: 512, NMS_THRESH: 0.8}
            TEST: {NMS_TYPE: nms_gpu, MULTI_CLASSES_NMS: False, NMS_PRE_MAXSIZE: 1024, NMS_POST_MAXSIZE: 100, NMS_THRESH: 0.7}
        ROI_GRID_POOL:
            GRID_SIZE: 6
            MLPS: [[64, 64], [64, 64]]
            POOL_RADIUS: [0.8, 1.6]
            NSAMPLE: [16, 16]
            POOL_METHOD: max_pool
        TARGET_CONFIG:
            BOX_CODER: ResidualCoder
            ROI_PER_IMAGE: 128
            FG_RATIO: 0.5
            SAMPLE_ROI_BY_EACH_CLASS: True
            CLS_SCORE_TYPE: roi_iou
            CLS_FG_THRESH: 0.75
            CLS_BG_THRESH: 0.25
            CLS_BG_THRESH_LO: 0.1
            HARD_BG_RATIO: 0.8
            REG_FG_THRESH: 0.55
        LOSS_CONFIG:
            CLS_LOSS: BinaryCrossEntropy
            REG_LOSS: smooth-l1
            CORNER_LOSS_REGULARIZATION: True
            LOSS_WEIGHTS: {
                'rcnn_cls_weight': 1.0,
                'rcnn_reg_weight': 1.0,
                'rcnn_corner_weight': 1.0,
                'code_weights': [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
            }
)";

DetectorConfig pv_config(const std::string& roi_head = kPvRcnnRoiHead) {
    ConfigLoadOptions o;
    o.data_dir = kData;
    return load_config_string("_BASE_CONFIG_: cfgs/kitti_models/second_iou.yaml\nMODEL:\n    NAME: PVRCNN\n"
                              "    PFE: {}\n    POINT_HEAD: {}\n" + roi_head,  // PVRCNN needs both (defaults)
                              "pv_test.yaml", o);
}

RoiHeadConfig small_config(int grid = 3) {
    RoiHeadConfig c;
    c.name = "PVRCNNHead";
    c.shared_fc = {16, 8};
    c.cls_fc = {8, 8};
    c.reg_fc = {8, 8};
    c.dp_ratio = 0.0;
    c.roi_grid_pool.head = "PVRCNNHead";
    c.roi_grid_pool.grid_size = grid;
    c.roi_grid_pool.mlps = {{6, 5}, {4}};
    c.roi_grid_pool.pool_radius = {0.6, 1.2};
    c.roi_grid_pool.nsample = {4, 8};
    return c;
}

Rois make_rois(const std::vector<std::vector<float>>& per_frame_boxes, int64_t batch) {
    Rois r;
    r.batch = batch;
    r.num_rois = int64_t(per_frame_boxes.size()) / batch;
    for (const auto& b : per_frame_boxes) r.boxes.insert(r.boxes.end(), b.begin(), b.end());
    r.scores.assign(size_t(batch * r.num_rois), 0.f);
    r.labels.assign(size_t(batch * r.num_rois), 1);
    r.count.assign(size_t(batch), r.num_rois);
    return r;
}

// Keypoints scattered around the ROIs of each frame: (N, 4) [b, x, y, z] and (N, C) features.
void keypoints(const Rois& rois, int64_t per_frame, int64_t C, uint64_t seed, Tensor* coords, Tensor* feats,
               DType dtype = DType::f32) {
    Rng rng(seed);
    std::vector<float> pc;
    for (int64_t b = 0; b < rois.batch; ++b)
        for (int64_t i = 0; i < per_frame; ++i) {
            const float* box = rois.box(b, i % rois.num_rois);
            pc.push_back(float(b));
            for (int a = 0; a < 3; ++a) pc.push_back(float(box[a] + rng.normal(0, 0.5 * box[3 + a] + 0.2)));
        }
    *coords = Tensor::from_vector<float>(pc, {rois.batch * per_frame, 4});
    *feats = test::randn({rois.batch * per_frame, C}, seed + 1, dtype);
}

std::vector<float> bits(const Tensor& t) { return t.to(DType::f32).to_vector<float>(); }

}  // namespace

// ---------------- RoI-grid points ----------------

TEST(PVRCNNHead, GridPointsOfAnAxisAlignedBox) {
    const std::vector<float> box = {1, 2, 3, 6, 3, 1.2f, 0};
    const std::vector<float> p = roi_grid_points(box.data(), 1, 6);
    ASSERT_EQ(p.size(), size_t(216 * 3));
    for (int ix = 0; ix < 6; ++ix)
        for (int iy = 0; iy < 6; ++iy)
            for (int iz = 0; iz < 6; ++iz) {  // nonzero() order: x index slowest, z fastest
                const float* q = p.data() + ((ix * 6 + iy) * 6 + iz) * 3;
                EXPECT_NEAR(q[0], 1 + (ix + 0.5) * 1.0 - 3, 1e-5);
                EXPECT_NEAR(q[1], 2 + (iy + 0.5) * 0.5 - 1.5, 1e-5);
                EXPECT_NEAR(q[2], 3 + (iz + 0.5) * 0.2 - 0.6, 1e-5);
            }
}

TEST(PVRCNNHead, GridPointsOfRotatedBoxes) {
    // Heading pi/2: local (x, y) -> (-y, x). Box 4 x 2 x 1 at (10, -5, 1), G = 2: local x +-1, y +-0.5, z +-0.25.
    const std::vector<float> box = {10, -5, 1, 4, 2, 1, float(M_PI / 2)};
    const std::vector<float> p = roi_grid_points(box.data(), 1, 2);
    const float want[8][3] = {{10.5f, -6, 0.75f}, {10.5f, -6, 1.25f}, {9.5f, -6, 0.75f}, {9.5f, -6, 1.25f},
                              {10.5f, -4, 0.75f}, {10.5f, -4, 1.25f}, {9.5f, -4, 0.75f}, {9.5f, -4, 1.25f}};
    for (int k = 0; k < 8; ++k)
        for (int a = 0; a < 3; ++a) EXPECT_NEAR(p[size_t(k * 3 + a)], want[k][a], 1e-5) << k << " " << a;
    // Heading -3pi/4 (and a second ROI in the same call): the points, rotated back by the heading about the
    // centre, are the local grid; the middle point of an odd grid is the centre itself.
    const std::vector<float> two = {0, 0, 0, 1, 1, 1, 0, -3, 7, -1, 5, 2.5f, 1.5f, float(-3 * M_PI / 4)};
    const std::vector<float> q = roi_grid_points(two.data(), 2, 3);
    const float* b = two.data() + 7;
    const double c = std::cos(double(b[6])), s = std::sin(double(b[6]));
    for (int ix = 0; ix < 3; ++ix)
        for (int iy = 0; iy < 3; ++iy)
            for (int iz = 0; iz < 3; ++iz) {
                const float* g = q.data() + (27 + (ix * 3 + iy) * 3 + iz) * 3;
                const double dx = g[0] - b[0], dy = g[1] - b[1];
                EXPECT_NEAR(dx * c + dy * s, (ix + 0.5) / 3 * b[3] - b[3] / 2, 1e-5);
                EXPECT_NEAR(-dx * s + dy * c, (iy + 0.5) / 3 * b[4] - b[4] / 2, 1e-5);
                EXPECT_NEAR(g[2] - b[2], (iz + 0.5) / 3 * b[5] - b[5] / 2, 1e-5);
            }
    const float* mid = q.data() + (27 + 13) * 3;
    EXPECT_NEAR(mid[0], -3, 1e-6);
    EXPECT_NEAR(mid[1], 7, 1e-6);
    EXPECT_NEAR(mid[2], -1, 1e-6);
    // The first point of the rotated box: local (-5/3, -2.5/3) rotated by -3pi/4.
    const double lx = -5.0 / 3, ly = -2.5 / 3;
    EXPECT_NEAR(q[27 * 3 + 0], -3 + lx * c - ly * s, 1e-5);
    EXPECT_NEAR(q[27 * 3 + 1], 7 + lx * s + ly * c, 1e-5);
}

TEST(PVRCNNHead, PointCoordsMustBeStackedInFrameOrder) {
    Tensor xyz;
    std::vector<int64_t> cnt;
    split_point_coords(Tensor::from_vector<float>({0, 1, 2, 3, 1, 4, 5, 6, 1, 7, 8, 9}, {3, 4}), 2, &xyz, &cnt);
    EXPECT_EQ(cnt, (std::vector<int64_t>{1, 2}));
    EXPECT_EQ(xyz.to_vector<float>(), (std::vector<float>{1, 2, 3, 4, 5, 6, 7, 8, 9}));
    EXPECT_NE(test::error_of([] {
                  Tensor x;
                  std::vector<int64_t> c;
                  split_point_coords(Tensor::from_vector<float>({1, 0, 0, 0, 0, 0, 0, 0}, {2, 4}), 2, &x, &c);
              }).find("batch index"),
              std::string::npos);
}

// ---------------- config and parameters ----------------

TEST(PVRCNNHead, ConfigChosenByNameWithStrictKeys) {
    DetectorConfig c = pv_config();
    ASSERT_TRUE(c.model.roi_head.has_value());
    const RoiHeadConfig& r = *c.model.roi_head;
    EXPECT_EQ(r.name, "PVRCNNHead");
    EXPECT_EQ(r.roi_grid_pool.grid_size, 6);
    EXPECT_EQ(r.roi_grid_pool.mlps, (std::vector<std::vector<int>>{{64, 64}, {64, 64}}));
    EXPECT_EQ(r.roi_grid_pool.pool_radius, (std::vector<double>{0.8, 1.6}));
    EXPECT_EQ(r.roi_grid_pool.nsample, (std::vector<int>{16, 16}));
    EXPECT_EQ(r.cls_fc, (std::vector<int>{256, 256}));
    EXPECT_TRUE(r.loss_config.corner_loss_regularization);
    EXPECT_DOUBLE_EQ(r.loss_config.loss_weights.rcnn_corner_weight, 1.0);
    EXPECT_NO_THROW(validate_config(c));
    // The effective config loads back to itself.
    ConfigLoadOptions o;
    o.data_dir = kData;
    EXPECT_EQ(config_to_yaml(load_config_string(config_to_yaml(c), "round.yaml", o)), config_to_yaml(c));
    // Keys of the other head are unknown; so is an unknown NAME.
    auto with = [](const std::string& from, const std::string& to) {
        std::string s = kPvRcnnRoiHead;
        s.replace(s.find(from), from.size(), to);
        return s;
    };
    EXPECT_NE(test::error_of([&] { pv_config(with("CLS_FC:", "IOU_FC:")); }).find("IOU_FC"), std::string::npos);
    EXPECT_NE(test::error_of([&] { pv_config(with("POOL_METHOD: max_pool", "IN_CHANNEL: 512")); }).find("unknown key"),
              std::string::npos);
    EXPECT_NE(test::error_of([&] { pv_config(with("NAME: PVRCNNHead", "NAME: PointRCNNHead")); }).find("PointRCNNHead"),
              std::string::npos);
    EXPECT_NE(test::error_of([&] { pv_config(with("'rcnn_cls_weight'", "'rcnn_iou_weight'")); }).find("rcnn_iou_weight"),
              std::string::npos);
    // The detector and its head must fit.
    DetectorConfig bad = pv_config();
    bad.model.name = "SECONDNetIoU";
    EXPECT_NE(test::error_of([&] { validate_config(bad); }).find("needs SECONDHead"), std::string::npos);
    bad = pv_config();
    bad.model.roi_head->roi_grid_pool.pool_radius = {0.8};
    EXPECT_NE(test::error_of([&] { validate_config(bad); }).find("one entry per radius"), std::string::npos);
}

TEST(PVRCNNHead, ParameterCountAndOpenPCDetNames) {
    const DetectorConfig c = pv_config();
    Rng rng(1);
    const std::shared_ptr<RoIHeadTemplate> h = build_roi_head(*c.model.roi_head, sparse::GridInfo{}, 128, rng);
    auto head = roi_head_cast<PVRCNNHead>(h, "PVRCNN");
    EXPECT_EQ(head->num_parameters(), 7436168);  // docs/detectors.md
    EXPECT_EQ(head->child("shared_fc_layer").num_parameters(), 7144448);
    EXPECT_EQ(head->pooled_channels(), 128);
    std::map<std::string, Shape> shapes;
    for (const auto& t : head->state_dict()) shapes[t.name] = t.tensor.shape();
    EXPECT_EQ(shapes.at("roi_grid_pool_layer.mlps.0.0.weight"), (Shape{64, 131, 1, 1}));
    EXPECT_EQ(shapes.at("roi_grid_pool_layer.mlps.1.3.weight"), (Shape{64, 64, 1, 1}));
    EXPECT_EQ(shapes.at("roi_grid_pool_layer.mlps.1.4.running_var"), (Shape{64}));
    EXPECT_TRUE(shapes.count("roi_grid_pool_layer.mlps.0.1.num_batches_tracked"));
    EXPECT_EQ(shapes.at("shared_fc_layer.0.weight"), (Shape{256, 27648, 1}));
    EXPECT_EQ(shapes.at("shared_fc_layer.4.weight"), (Shape{256, 256, 1}));  // 0 conv 1 bn 2 relu 3 dropout
    EXPECT_EQ(shapes.at("cls_layers.7.weight"), (Shape{1, 256, 1}));
    EXPECT_EQ(shapes.at("reg_layers.7.weight"), (Shape{7, 256, 1}));
    EXPECT_EQ(shapes.at("reg_layers.7.bias"), (Shape{7}));
    // The last reg layer is N(0, 0.001); the others xavier (std sqrt(2 / (256 + 256)) = 0.0625).
    auto stddev = [&](const std::string& name) {
        for (const auto& t : head->state_dict())
            if (t.name == name) {
                const std::vector<float> v = t.tensor.to_vector<float>();
                double s = 0;
                for (float x : v) s += double(x) * x;
                return std::sqrt(s / double(v.size()));
            }
        return -1.0;
    };
    EXPECT_NEAR(stddev("reg_layers.7.weight"), 0.001, 0.0002);
    EXPECT_NEAR(stddev("cls_layers.4.weight"), 0.0625, 0.005);
    // A SECOND-IoU detector cannot take it.
    EXPECT_NE(test::error_of([&] { roi_head_cast<SECONDHead>(h, "SECONDNetIoU"); }).find("SECONDNetIoU cannot use"),
              std::string::npos);
}

// ---------------- gradients ----------------

TEST(PVRCNNHead, GradcheckGridPoolAndSharedFc) {
    // Two frames, two ROIs each (one rotated), G = 2, two radii: f64 features, SA parameters and the
    // shared FC (Conv1d + BN1d (batch statistics) + ReLU + Conv1d) as a head in train mode composes them.
    const Rois rois = make_rois({{0, 0, 0, 2, 1.5f, 1, 0.3f}, {3, 1, 0.5f, 1.5f, 1, 1, -1.2f},
                                 {-2, 4, 0, 2, 1, 1.2f, 2.0f}, {1, 5, 0, 1, 1, 1, 0}}, 2);
    Tensor coords, feats;
    keypoints(rois, 20, 3, 7, &coords, &feats, DType::f64);
    Tensor xyz;
    std::vector<int64_t> cnt;
    split_point_coords(coords, 2, &xyz, &cnt);
    const int G = 2;
    const int64_t P = 8;
    const Tensor centres = Tensor::from_vector<float>(roi_grid_points(rois.boxes.data(), 4, G), {4 * P, 3});
    auto layer = [](int64_t ci, int64_t co, uint64_t seed) {
        point::SharedMlpLayer l;
        l.weight = test::randn({co, ci}, seed, DType::f64, 1.0 / std::sqrt(double(ci)));
        l.gamma = add_scalar(abs(test::randn({co}, seed + 1, DType::f64)), 0.5);
        l.beta = test::randn({co}, seed + 2, DType::f64, 0.3);
        l.running_mean = Tensor::zeros({co}, DType::f64);
        l.running_var = Tensor::ones({co}, DType::f64);
        return l;
    };
    const point::SharedMlpLayer a0 = layer(6, 4, 10), a1 = layer(4, 3, 20), b0 = layer(6, 2, 30);
    const Tensor fc0 = test::randn({5, (3 + 2) * P}, 40, DType::f64, 0.2), fc1 = test::randn({3, 5}, 41, DType::f64, 0.4);
    const Tensor g0 = add_scalar(abs(test::randn({5}, 42, DType::f64)), 0.5), be0 = test::randn({5}, 43, DType::f64, 0.2);
    auto f = [&](const std::vector<Tensor>& in) {
        std::vector<point::SAScale> sc = {{0.9f, 4, {a0, a1}}, {1.8f, 6, {b0}}};
        sc[0].mlp[0].weight = in[1];
        sc[0].mlp[1].gamma = in[2];
        sc[1].mlp[0].weight = in[3];
        const std::vector<int64_t> ccnt = {2 * P, 2 * P};
        const Tensor pooled = flatten_roi_grid(point::stack_sa_msg_fused(xyz, cnt, centres, ccnt, in[0], sc, true), P);
        Tensor rm = Tensor::zeros({5}, DType::f64), rv = Tensor::ones({5}, DType::f64);
        const Tensor h = batch_norm_relu(linear(pooled, in[4], Tensor()), g0, be0, rm, rv, true, 0.1, 1e-5);
        return linear(h, fc1, Tensor());
    };
    test::gradcheck("roi_grid_pool + shared_fc", f, {feats, a0.weight.clone(), a1.gamma.clone(), b0.weight.clone(), fc0.clone()},
                    1e-6, 1e-5);
}

TEST(PVRCNNHead, CornerLossHandValuesAndGradcheck) {
    const std::vector<double> gt = {1, 2, 0.5, 4, 2, 1.5, 0.4};
    auto loss_of = [&](std::vector<double> p) {
        return get_corner_loss_lidar(Tensor::from_vector<double>(p, {1, 7}), Tensor::from_vector<double>(gt, {1, 7})).item();
    };
    EXPECT_NEAR(loss_of(gt), 0.0, 1e-12);
    std::vector<double> flipped = gt;
    flipped[6] += M_PI;  // the flipped GT matches
    EXPECT_NEAR(loss_of(flipped), 0.0, 1e-12);
    std::vector<double> shifted = gt;
    shifted[0] += 0.5;  // every corner 0.5 away: smooth-L1 beta 1 -> 0.5 * 0.25
    EXPECT_NEAR(loss_of(shifted), 0.125, 1e-12);
    shifted[0] += 1.5;  // 2 away -> 2 - 0.5
    EXPECT_NEAR(loss_of(shifted), 1.5, 1e-12);
    std::vector<double> taller = gt;
    taller[5] += 0.4;  // top and bottom corners 0.2 away, both flips alike
    EXPECT_NEAR(loss_of(taller), 0.5 * 0.04, 1e-12);

    Rng rng(3);
    std::vector<double> g, p;
    for (int i = 0; i < 4; ++i) {
        const double box[7] = {rng.normal(0, 3), rng.normal(0, 3), rng.normal(0, 1), 3 + rng.uniform(), 1.5 + rng.uniform(),
                               1.4 + rng.uniform(), rng.uniform(-3, 3)};
        for (int a = 0; a < 7; ++a) g.push_back(box[a]), p.push_back(box[a] + rng.normal(0, a == 6 ? 0.3 : 0.6));
    }
    p[6] += M_PI;  // one prediction closest to the flipped GT
    const Tensor gtt = Tensor::from_vector<double>(g, {4, 7});
    test::gradcheck("get_corner_loss_lidar", [&](const std::vector<Tensor>& in) { return get_corner_loss_lidar(in[0], gtt); },
                    {Tensor::from_vector<double>(p, {4, 7})}, 1e-6, 1e-6);
    // And through the decoding of codes against ROIs (what the loss differentiates).
    const std::vector<float> rois = {0, 0, 0, 4, 2, 1.5f, 0.3f, 5, -3, 1, 3, 1.6f, 1.5f, -2.0f,
                                     1, 1, 0, 1, 0.6f, 1.7f, 1.0f, -4, 2, 0.5f, 4.2f, 1.8f, 1.6f, 3.0f};
    test::gradcheck("decode_roi_boxes + corner loss",
                    [&](const std::vector<Tensor>& in) { return get_corner_loss_lidar(decode_roi_boxes(in[0], rois), gtt); },
                    {test::randn({4, 7}, 5, DType::f64, 0.3)}, 1e-6, 1e-6);
}

// ---------------- decoding and losses ----------------

TEST(PVRCNNHead, DecodingAgainstTheRoi) {
    RoiHeadConfig cfg = small_config();
    Rng rng(4);
    PVRCNNHead head(cfg, 5, rng);
    const Rois rois = make_rois({{10, -5, 1, 4, 3, 1.5f, float(M_PI / 2)}, {0, 0, 0, 2, 2, 2, 0}}, 1);
    std::vector<float> codes(14, 0.f);
    codes[7] = 1.0f;             // second ROI: x moves by the diagonal sqrt(8)
    codes[10] = std::log(2.f);   // and doubles dx
    codes[13] = 0.25f;           // heading + 0.25
    const std::vector<float> b = head.predicted_boxes(rois, Tensor::from_vector<float>(codes, {2, 7}));
    for (int a = 0; a < 7; ++a) EXPECT_NEAR(b[size_t(a)], rois.boxes[size_t(a)], 1e-5);  // zero codes: the ROI
    EXPECT_NEAR(b[7], std::sqrt(8.0), 1e-5);
    EXPECT_NEAR(b[10], 4.0, 1e-5);
    EXPECT_NEAR(b[13], 0.25, 1e-6);
    // Code x of a ROI heading pi/2 moves along +y; the differentiable decode agrees with predicted_boxes.
    std::vector<float> c2 = {0.5f, 0, 0.2f, 0.1f, -0.1f, 0, 0.3f};
    const std::vector<float> first(rois.boxes.begin(), rois.boxes.begin() + 7);
    const std::vector<float> b2 = head.predicted_boxes(make_rois({first}, 1), Tensor::from_vector<float>(c2, {1, 7}));
    EXPECT_NEAR(b2[0], 10, 1e-5);
    EXPECT_NEAR(b2[1], -5 + 0.5 * 5, 1e-5);
    const std::vector<float> d = decode_roi_boxes(Tensor::from_vector<float>(c2, {1, 7}), first).to_vector<float>();
    for (int a = 0; a < 7; ++a) EXPECT_NEAR(d[size_t(a)], b2[size_t(a)], 1e-5) << a;
}

TEST(PVRCNNHead, LossesAtExactTargetsAndLabels) {
    RoiHeadConfig cfg = small_config();
    Rng rng(5);
    PVRCNNHead head(cfg, 5, rng);
    const Rois rois = make_rois({{0, 0, 0, 4, 2, 1.5f, 0.3f}, {6, 1, 0, 3.5f, 1.7f, 1.4f, -1.0f}, {9, 9, 0, 1, 1, 1, 0}}, 1);
    RoiTargets t;
    t.rois = rois;
    t.cls_labels = {1.0f, 0.6f, 0.0f};
    t.reg_valid = {1, 1, 0};
    // GT: the first ROI moved and resized, the second turned by pi (canonical heading in [-pi/2, pi/2]).
    t.gt_of_rois = {0.3f, -0.2f, 0.1f, 4.4f, 1.9f, 1.6f, 0.5f, 1, 6, 1, 0, 3.5f, 1.7f, 1.4f, float(-1.0 + M_PI), 1,
                    0, 0, 0, 0, 0, 0, 0, 0};
    std::vector<float> can(21, 0.f);
    for (int r = 0; r < 2; ++r) {  // canonical transform as the ProposalTargetLayer
        const float* g = t.gt_of_rois.data() + r * 8;
        const float* b = rois.boxes.data() + r * 7;
        const double dx = g[0] - b[0], dy = g[1] - b[1], c = std::cos(-b[6]), s = std::sin(-b[6]);
        can[size_t(r * 7 + 0)] = float(dx * c - dy * s);
        can[size_t(r * 7 + 1)] = float(dx * s + dy * c);
        can[size_t(r * 7 + 2)] = g[2] - b[2];
        for (int a = 3; a < 6; ++a) can[size_t(r * 7 + a)] = g[a];
        double h = std::fmod(double(g[6]) - b[6], 2 * M_PI);
        if (h < 0) h += 2 * M_PI;
        if (h > M_PI / 2 && h < 3 * M_PI / 2) h = std::fmod(h + M_PI, 2 * M_PI);
        if (h > M_PI) h -= 2 * M_PI;
        can[size_t(r * 7 + 6)] = float(h);
    }
    t.gt_canonical = can;
    // rcnn_reg = the exact codes (row 3 arbitrary: not reg-valid), rcnn_cls = logit(label).
    std::vector<float> anchors(21, 0.f), codes(21, 0.f);
    for (int r = 0; r < 3; ++r)
        for (int a = 3; a < 6; ++a) anchors[size_t(r * 7 + a)] = rois.boxes[size_t(r * 7 + a)];
    ResidualCoder().encode(can.data(), anchors.data(), 2, codes.data());
    codes[14] = 5.f;
    PVRCNNHeadOutput o;
    o.rois = rois;
    o.rcnn_reg = Tensor::from_vector<float>(codes, {3, 7});
    o.rcnn_cls = Tensor::from_vector<float>({20.f, float(std::log(0.6 / 0.4)), -20.f}, {3, 1});
    const PVRCNNHeadLoss l = head.loss(o, t);
    EXPECT_EQ(l.fg, 2);
    EXPECT_NEAR(l.rcnn_loss_reg.item(), 0.0, 1e-9);
    EXPECT_NEAR(l.rcnn_loss_corner.item(), 0.0, 1e-5);  // the flipped GT of the second ROI
    const double h06 = -(0.6 * std::log(0.6) + 0.4 * std::log(0.4));  // BCE at p = label = 0.6
    EXPECT_NEAR(l.rcnn_loss_cls.item(), h06 / 3, 1e-5);
    EXPECT_NEAR(l.total.item(), l.rcnn_loss_cls.item() + l.rcnn_loss_reg.item() + l.rcnn_loss_corner.item(), 1e-7);
    // Off by 0.05 in x on the first ROI's code: smooth-L1 beta 1/9 -> 0.5 * 0.05^2 * 9, over 2 fg.
    codes[0] += 0.05f;
    o.rcnn_reg = Tensor::from_vector<float>(codes, {3, 7});
    EXPECT_NEAR(head.loss(o, t).rcnn_loss_reg.item(), 0.5 * 0.0025 * 9 / 2, 1e-6);
}

TEST(PVRCNNHead, OverfitsSampledRoisWithAdam) {
    // Two frames with two cars each, ROIs jittered around them plus background boxes, sampled once by
    // the ProposalTargetLayer (16 per frame); keypoints on the cars with features that encode the
    // offset to the car's centre. 60 Adam steps on these fixed targets: every loss term falls.
    RoiHeadConfig cfg = small_config(3);
    cfg.target_config.roi_per_image = 16;
    Rng rng(21);
    PVRCNNHead head(cfg, 5, rng);
    std::vector<GtBoxes> gt(2);
    gt[0].boxes = {0, 0, 0, 4, 1.8f, 1.5f, 0.3f, 8, 3, 0, 3.8f, 1.7f, 1.5f, -2.0f};
    gt[1].boxes = {-5, 6, 0, 4.2f, 1.9f, 1.6f, 1.4f, 3, -7, 0, 4, 1.8f, 1.5f, 3.0f};
    gt[0].labels = gt[1].labels = {1, 1};
    std::vector<std::vector<float>> boxes;
    Rng jr(22);
    for (int b = 0; b < 2; ++b)
        for (int i = 0; i < 24; ++i) {
            const float* g = gt[size_t(b)].boxes.data() + (i % 2) * 7;
            const double s = i < 16 ? 0.25 : 3.0;  // 16 near the cars, 8 background
            boxes.push_back({float(g[0] + jr.normal(0, s)), float(g[1] + jr.normal(0, s)), float(g[2] + jr.normal(0, 0.1)),
                             float(g[3] * (1 + jr.normal(0, 0.05))), float(g[4] * (1 + jr.normal(0, 0.05))),
                             float(g[5] * (1 + jr.normal(0, 0.05))), float(g[6] + jr.normal(0, 0.2))});
        }
    const Rois proposals = make_rois(boxes, 2);
    Rng sampler(23);
    const RoiTargets t = head.target_layer().forward(proposals, gt, sampler);
    ASSERT_EQ(t.rois.num_rois, 16);
    std::vector<float> pc, fv;
    for (int b = 0; b < 2; ++b)
        for (int i = 0; i < 200; ++i) {
            const float* g = gt[size_t(b)].boxes.data() + (i % 2) * 7;
            const double u = jr.uniform(-0.5, 0.5), v = jr.uniform(-0.5, 0.5), w = jr.uniform(-0.5, 0.5);
            const double c = std::cos(g[6]), s = std::sin(g[6]);
            pc.insert(pc.end(), {float(b), float(g[0] + u * g[3] * c - v * g[4] * s), float(g[1] + u * g[3] * s + v * g[4] * c),
                                 float(g[2] + w * g[5])});
            fv.insert(fv.end(), {float(u), float(v), float(w), float(c), float(s)});
        }
    const Tensor coords = Tensor::from_vector<float>(pc, {400, 4}), feats = Tensor::from_vector<float>(fv, {400, 5});
    nn::ParamStore store(head);
    nn::Adam adam(store, 0.01, 0.9, 0.99);
    std::vector<PVRCNNHeadLoss> hist;
    for (int step = 0; step < 60; ++step) {
        adam.zero_grad();
        const PVRCNNHeadOutput o = head.forward(coords, feats, t.rois);
        hist.push_back(head.loss(o, t));
        ASSERT_TRUE(std::isfinite(hist.back().total.item())) << step;
        backward(hist.back().total);
        adam.step();
    }
    ASSERT_GT(hist.front().fg, 0);
    EXPECT_LT(hist.back().rcnn_loss_cls.item(), 0.5 * hist.front().rcnn_loss_cls.item());
    EXPECT_LT(hist.back().rcnn_loss_reg.item(), 0.5 * hist.front().rcnn_loss_reg.item());
    EXPECT_LT(hist.back().rcnn_loss_corner.item(), 0.5 * hist.front().rcnn_loss_corner.item());
    head.eval();
    const PVRCNNHeadOutput o = head.forward(coords, feats, t.rois);
    const std::vector<Detections> d = head.post_processing(o, PostProcessingConfig{});
    ASSERT_EQ(d.size(), 2u);
    EXPECT_FALSE(d[0].boxes.empty());
}

// ---------------- chunking and threads ----------------

TEST(PVRCNNHead, ChunkedPoolingIsBitIdenticalInEvalMode) {
    RoiHeadConfig cfg = small_config(6);
    cfg.roi_grid_pool.mlps = {{8, 8}, {8, 8}};
    Rng rng(6);
    PVRCNNHead head(cfg, 12, rng);
    head.eval();
    std::vector<std::vector<float>> boxes;
    Rng br(7);
    for (int i = 0; i < 10; ++i)
        boxes.push_back({float(br.normal(0, 4)), float(br.normal(0, 4)), float(br.normal(0, 0.5)), float(3 + br.uniform()),
                         float(1.5 + br.uniform()), float(1.4 + br.uniform() * 0.3), float(br.uniform(-3, 3))});
    const Rois rois = make_rois(boxes, 2);
    Tensor coords, feats;
    keypoints(rois, 300, 12, 8, &coords, &feats);
    NoGradGuard ng;
    head.set_roi_chunk(0);
    const PVRCNNHeadOutput whole = head.forward(coords, feats, rois);
    for (int64_t chunk : {1, 2, 3, 7}) {
        head.set_roi_chunk(chunk);
        const PVRCNNHeadOutput c = head.forward(coords, feats, rois);
        EXPECT_EQ(bits(c.pooled_features), bits(whole.pooled_features)) << "chunk " << chunk;
        EXPECT_EQ(bits(c.rcnn_reg), bits(whole.rcnn_reg)) << "chunk " << chunk;
    }
    // And the pooling is not trivially constant: ROIs differ.
    const std::vector<float> p = bits(whole.pooled_features);
    const int64_t w = whole.pooled_features.size(1);
    EXPECT_NE(std::vector<float>(p.begin(), p.begin() + w), std::vector<float>(p.begin() + w, p.begin() + 2 * w));
}

#ifdef _OPENMP
TEST(PVRCNNHead, ThreadCountIndependentForwardAndBackward) {
    RoiHeadConfig cfg = small_config(6);
    cfg.roi_grid_pool.mlps = {{8, 8}, {8, 8}};
    std::vector<std::vector<float>> boxes;
    Rng br(9);
    for (int i = 0; i < 8; ++i)
        boxes.push_back({float(br.normal(0, 4)), float(br.normal(0, 4)), 0.f, float(3 + br.uniform()), 1.8f, 1.5f,
                         float(br.uniform(-3, 3))});
    const Rois rois = make_rois(boxes, 2);
    Tensor coords, feats;
    keypoints(rois, 400, 12, 10, &coords, &feats);
    for (bool training : {true, false}) {
        auto run = [&] {
            Rng rng(11);
            PVRCNNHead head(cfg, 12, rng);
            head.train(training);
            Tensor f = feats.clone();
            f.set_requires_grad(true);
            const PVRCNNHeadOutput o = head.forward(coords, f, rois);
            backward(sum(o.rcnn_cls) + sum(o.rcnn_reg * o.rcnn_reg) + sum(o.shared_features));
            std::vector<Tensor> out = {o.pooled_features, o.shared_features, o.rcnn_cls, o.rcnn_reg, f.grad()};
            for (const auto& p : head.named_parameters()) out.push_back(p.tensor.grad());
            for (const auto& b : head.named_buffers())
                if (b.tensor.dtype() != DType::i64) out.push_back(b.tensor);
            return out;
        };
        const auto r = test::on_default_and_one_thread(run);
        EXPECT_EQ(r.first, r.second) << (training ? "train" : "eval");
    }
}
#endif

// ---------------- memory (run by hand, one case per process) ----------------
// build/bin/test_detectors --gtest_also_run_disabled_tests --gtest_filter='PVRCNNHeadMemory.*EvalChunked'
// prints the peak resident set growth of one head forward at pv_rcnn.yaml's sizes: 2048 keypoints of
// 128 channels, 128 ROIs, GRID_SIZE 6, two radii of nsample 16. Not part of the suite (it measures).
namespace {

int64_t status_kb(const char* key) {
    FILE* f = std::fopen("/proc/self/status", "r");
    if (!f) return -1;
    char line[256];
    int64_t v = -1;
    while (std::fgets(line, sizeof line, f))
        if (std::strncmp(line, key, std::strlen(key)) == 0) v = std::atoll(line + std::strlen(key));
    std::fclose(f);
    return v;
}

void peak_rss_case(bool training, int64_t chunk, bool with_backward) {
    const DetectorConfig c = pv_config();
    Rng rng(1);
    PVRCNNHead head(*c.model.roi_head, 128, rng);
    head.train(training);
    head.set_roi_chunk(chunk);
    std::vector<std::vector<float>> boxes;
    Rng br(2);
    for (int i = 0; i < 128; ++i)
        boxes.push_back({float(br.uniform(0, 70)), float(br.uniform(-35, 35)), -1.f, float(3.5 + br.uniform()), 1.7f,
                         1.5f, float(br.uniform(-3, 3))});
    const Rois rois = make_rois(boxes, 1);
    Tensor coords, feats;
    keypoints(rois, 2048, 128, 3, &coords, &feats);
    feats.set_requires_grad(with_backward);
    const int64_t before = status_kb("VmRSS:");
    FILE* f = std::fopen("/proc/self/clear_refs", "w");  // "5": reset VmHWM to the current RSS
    ASSERT_TRUE(f != nullptr);
    std::fputs("5", f);
    std::fclose(f);
    {
        std::unique_ptr<NoGradGuard> ng;
        if (!with_backward) ng = std::make_unique<NoGradGuard>();
        const PVRCNNHeadOutput o = head.forward(coords, feats, rois);
        if (with_backward) backward(sum(o.rcnn_cls) + sum(o.rcnn_reg));
    }
    const int64_t peak = status_kb("VmHWM:");
    std::printf("PVRCNNHead %s forward%s, roi_chunk %lld: RSS before %.1f MB, peak %.1f MB, growth %.1f MB\n",
                training ? "train" : "eval", with_backward ? " + backward" : " (no grad)", (long long)chunk,
                before / 1024.0, peak / 1024.0, (peak - before) / 1024.0);
}

}  // namespace

TEST(PVRCNNHeadMemory, DISABLED_EvalChunked) { peak_rss_case(false, 16, false); }
TEST(PVRCNNHeadMemory, DISABLED_EvalUnchunked) { peak_rss_case(false, 0, false); }
TEST(PVRCNNHeadMemory, DISABLED_TrainForward) { peak_rss_case(true, 0, false); }
TEST(PVRCNNHeadMemory, DISABLED_TrainForwardBackward) { peak_rss_case(true, 0, true); }
