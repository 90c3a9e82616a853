// Golden test of PVRCNNHead (PV-RCNN's second stage, OpenPCDet pcdet/models/roi_heads/pvrcnn_head.py
// with roi_head_template.py's losses; docs/detectors.md) against the CPU PyTorch rewrite of
// tools/record_golden_pvrcnn_head.py: two frames of 40 / 30 keypoints with 5 channels, three ROIs per
// frame (one far from every keypoint: empty balls), GRID_SIZE 6, two radii, SHARED_FC [16, 8], CLS_FC
// and REG_FC [8, 8], seeded weights. In train and eval mode: the RoI-grid points, pooled features,
// shared features, cls / reg outputs, refined boxes, the three losses, the gradients of
// losses + sum(shared_features * probe) for every parameter and the keypoint features, and (train) the
// BatchNorm running statistics after the step.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "detectors/roi_heads/pvrcnn_head.h"
#include "lib/ops/ops.h"
#include "nn/checkpoint.h"
#include "tests/golden/golden_load.h"

namespace lsf::det {
namespace {

using golden::all_close;
using golden::GoldenFile;

const GoldenFile& pv_golden() {
    static const GoldenFile g(golden::golden_path("pvrcnn_head.lsfckp"));
    return g;
}

void check_pvrcnn_head(const std::string& mode, int64_t roi_chunk) {
    const GoldenFile& g = pv_golden();
    const std::vector<int> ints = g.ints("cfg/ints");  // C, GRID_SIZE, B, R
    RoiHeadConfig cfg;
    cfg.name = cfg.roi_grid_pool.head = "PVRCNNHead";
    cfg.shared_fc = g.ints("cfg/SHARED_FC");
    cfg.cls_fc = g.ints("cfg/CLS_FC");
    cfg.reg_fc = g.ints("cfg/REG_FC");
    cfg.dp_ratio = 0.0;
    cfg.roi_grid_pool.grid_size = ints[1];
    cfg.roi_grid_pool.mlps = {g.ints("cfg/MLPS/0"), g.ints("cfg/MLPS/1")};
    cfg.roi_grid_pool.pool_radius = g.doubles("cfg/POOL_RADIUS");
    cfg.roi_grid_pool.nsample = g.ints("cfg/NSAMPLE");
    Rng rng(3);
    nn::Module net("Net");
    auto head = net.register_module("roi_head", std::make_shared<PVRCNNHead>(cfg, ints[0], rng));
    nn::load_state_dict(net, g.with_prefix("init/"), /*strict=*/true, g.path() + " init/");
    net.train(mode == "train");
    head->set_roi_chunk(roi_chunk);

    const Tensor& boxes = g.get("in/rois");  // (B, R, 7)
    Rois rois;
    rois.batch = boxes.size(0);
    rois.num_rois = boxes.size(1);
    rois.boxes = boxes.to_vector<float>();
    rois.scores.assign(size_t(rois.batch * rois.num_rois), 0.f);
    rois.labels.assign(size_t(rois.batch * rois.num_rois), 1);
    rois.count.assign(size_t(rois.batch), rois.num_rois);
    RoiTargets t;
    t.rois = rois;
    t.cls_labels = g.get("in/cls_labels").to_vector<float>();
    for (int64_t v : g.get("in/reg_valid").to_vector<int64_t>()) t.reg_valid.push_back(int(v));
    t.gt_canonical = g.get("in/gt_canonical").to_vector<float>();
    for (float v : g.get("in/gt_of_rois").to_vector<float>()) t.gt_of_rois.push_back(v);
    {  // (n, 7) -> (n, 8) with the label column
        std::vector<float> w;
        for (size_t i = 0; i < t.gt_of_rois.size(); i += 7) {
            w.insert(w.end(), t.gt_of_rois.begin() + long(i), t.gt_of_rois.begin() + long(i) + 7);
            w.push_back(1.f);
        }
        t.gt_of_rois = w;
    }

    Tensor feats = g.get("in/point_features").clone();
    feats.set_requires_grad(true);
    const PVRCNNHeadOutput o = head->forward(g.get("in/point_coords"), feats, rois);
    const PVRCNNHeadLoss l = head->loss(o, t);
    const Tensor total = l.total + sum(o.shared_features * g.get("in/probe"));
    backward(total);

    const std::string p = mode + "/";
    const int64_t n = rois.batch * rois.num_rois, P = int64_t(ints[1]) * ints[1] * ints[1];
    const Tensor grid = Tensor::from_vector<float>(roi_grid_points(rois.boxes.data(), n, ints[1]), {n, P, 3});
    EXPECT_TRUE(all_close(mode + " grid points", grid, g.get(p + "out/grid_points"), 1e-6, 1e-6));
    EXPECT_TRUE(all_close(mode + " pooled_features", o.pooled_features, g.get(p + "out/pooled_features")));
    EXPECT_TRUE(all_close(mode + " shared_features", o.shared_features, g.get(p + "out/shared_features")));
    EXPECT_TRUE(all_close(mode + " rcnn_cls", o.rcnn_cls, g.get(p + "out/rcnn_cls")));
    EXPECT_TRUE(all_close(mode + " rcnn_reg", o.rcnn_reg, g.get(p + "out/rcnn_reg")));
    const Tensor refined = Tensor::from_vector<float>(head->predicted_boxes(rois, o.rcnn_reg), {n, 7});
    EXPECT_TRUE(all_close(mode + " refined boxes", refined, g.get(p + "out/boxes")));
    for (const char* name : {"rcnn_loss_cls", "rcnn_loss_reg", "rcnn_loss_corner"}) {
        const double ref = g.get(p + "loss/" + name).item();
        const Tensor& got = std::string(name) == "rcnn_loss_cls" ? l.rcnn_loss_cls
                            : std::string(name) == "rcnn_loss_reg" ? l.rcnn_loss_reg : l.rcnn_loss_corner;
        EXPECT_NEAR(got.item(), ref, 1e-5 * std::abs(ref) + 1e-7) << mode << " " << name;
        EXPECT_GT(std::abs(ref), 1e-4) << name << " is not exercised";
    }
    EXPECT_NEAR(total.item(), g.get(p + "total").item(), 1e-4 * std::abs(g.get(p + "total").item()) + 1e-5);
    EXPECT_TRUE(all_close(mode + " d / d point_features", feats.grad(), g.get(p + "grad/point_features")));
    for (const nn::NamedTensor& q : net.named_parameters()) {
        ASSERT_TRUE(q.tensor.grad().defined()) << mode << ": no gradient for " << q.name;
        EXPECT_TRUE(all_close(mode + " d / d " + q.name, q.tensor.grad(), g.get(p + "grad/" + q.name)));
    }
    double worst_out = 0, worst_grad = golden::max_scaled_error(feats.grad(), g.get(p + "grad/point_features"));
    for (const char* k : {"pooled_features", "shared_features", "rcnn_cls", "rcnn_reg"}) {
        const Tensor& got = std::string(k) == "pooled_features" ? o.pooled_features
                            : std::string(k) == "shared_features" ? o.shared_features
                            : std::string(k) == "rcnn_cls" ? o.rcnn_cls : o.rcnn_reg;
        worst_out = std::max(worst_out, golden::max_scaled_error(got, g.get(p + "out/" + k)));
    }
    for (const nn::NamedTensor& q : net.named_parameters())
        worst_grad = std::max(worst_grad, golden::max_scaled_error(q.tensor.grad(), g.get(p + "grad/" + q.name)));
    std::printf("PVRCNNHead %s (roi_chunk %lld): outputs within %.2g, gradients within %.2g of max|ref|\n",
                mode.c_str(), (long long)roi_chunk, worst_out, worst_grad);
    for (const nn::NamedTensor& b : net.named_buffers()) {
        const Tensor& ref = mode == "train" ? g.get("train/state/" + b.name) : g.get("init/" + b.name);
        if (b.tensor.dtype() == DType::i64)
            EXPECT_EQ(b.tensor.item(), ref.item()) << mode << " " << b.name;
        else
            EXPECT_TRUE(all_close(mode + " " + b.name, b.tensor, ref, 1e-5, 1e-6));
    }
}

TEST(GoldenPVRCNNHead, TrainMode) { check_pvrcnn_head("train", 0); }
TEST(GoldenPVRCNNHead, EvalMode) { check_pvrcnn_head("eval", 0); }
TEST(GoldenPVRCNNHead, EvalModeChunked) { check_pvrcnn_head("eval", 1); }

}  // namespace
}  // namespace lsf::det
