// Golden test of PV-RCNN's first half against data/golden/pv_rcnn_point.lsfckp, recorded by
// tools/record_golden_pv.py (a CPU rewrite of OpenPCDet's VoxelSetAbstraction and PointHeadSimple with
// seeded weights): two frames of raw points with intensity, two sparse levels (x_conv1, x_conv2 at
// stride 2, the latter with INPUT_CHANNELS), a BEV map, FEATURES_SOURCE [bev, x_conv2, raw_points,
// x_conv1] (concatenated as bev, raw_points, x_conv2, x_conv1), 24 keypoints per frame. Eval and
// training mode: keypoints exactly, the pre- and post-fusion features, the point head's logits and
// scores, the point labels exactly, point_loss_cls, every parameter gradient and the gradients into
// the sparse features and the map of loss + probes, and the BatchNorm buffers after the step.
#include <gtest/gtest.h>

#include <cstdio>

#include "detectors/backbones_3d/pfe/voxel_set_abstraction.h"
#include "detectors/dense_heads/point_head_simple.h"
#include "lib/ops/ops.h"
#include "nn/checkpoint.h"
#include "tests/golden/golden_load.h"

namespace lsf::det {
namespace {

using golden::all_close;
using golden::GoldenFile;

const GoldenFile& pv_file() {
    static const GoldenFile g(golden::golden_path("pv_rcnn_point.lsfckp"));
    return g;
}

PfeConfig pfe_config() {  // record_golden_pv.py's PFE
    PfeConfig c;
    c.num_keypoints = 24;
    c.num_output_features = 8;
    c.features_source = {"bev", "x_conv2", "raw_points", "x_conv1"};
    c.sa_layer.raw_points = {1, {}, {{4, 4}, {5}}, {0.4, 0.8}, {4, 8}};
    c.sa_layer.x_conv1 = {1, {}, {{3, 4}, {4}}, {0.3, 0.6}, {4, 4}};
    c.sa_layer.x_conv2 = {2, 5, {{6}, {4, 6}}, {0.6, 1.2}, {4, 8}};
    return c;
}

void check_mode(const std::string& mode) {
    const GoldenFile& g = pv_file();
    const sparse::GridInfo grid = sparse::make_grid_info({0, -4, -1, 6.4, 4, 1}, {0.1, 0.1, 0.2}, 8);
    Rng rng(1);
    nn::Module net("Net");
    auto pfe = net.register_module("pfe", std::make_shared<VoxelSetAbstraction>(pfe_config(), grid, 6, 4,
                                                                                std::vector<int64_t>{3, 5, 1, 1}, rng));
    PointHeadConfig hc;
    hc.cls_fc = {8, 6};
    auto head = net.register_module(
        "point_head", std::make_shared<PointHeadSimple>(hc, 1, pfe->num_point_features_before_fusion(), rng));
    std::vector<nn::NamedTensor> init = g.with_prefix("init/");  // float64 values of float32 numbers
    for (nn::NamedTensor& t : init)
        if (t.tensor.dtype() == DType::f64) t.tensor = t.tensor.to(DType::f32);
    nn::load_state_dict(net, init, /*strict=*/true, g.path() + " init/");
    net.train(mode == "train");

    const std::vector<float> raw = g.get("points").to_vector<float>();  // (N, 5) b x y z intensity
    const int64_t N = int64_t(raw.size() / 5);
    std::vector<float> xyz, inten;
    StackedPoints pts;
    pts.cnt = {0, 0};
    for (int64_t i = 0; i < N; ++i) {
        xyz.insert(xyz.end(), raw.begin() + i * 5 + 1, raw.begin() + i * 5 + 4);
        inten.push_back(raw[size_t(i * 5 + 4)]);
        ++pts.cnt[size_t(raw[size_t(i * 5)])];
    }
    pts.xyz = Tensor::from_vector<float>(xyz, {N, 3});
    pts.features = Tensor::from_vector<float>(inten, {N, 1});
    Tensor f1 = g.get("x_conv1/features").to(DType::f32), f2 = g.get("x_conv2/features").to(DType::f32);
    Tensor bev = g.get("spatial_features").to(DType::f32);
    for (Tensor* t : {&f1, &f2, &bev}) t->set_requires_grad(true);
    Backbone3dOutput b3;
    b3.x_conv1 = sparse::sparse_tensor(f1, g.get("x_conv1/indices"), grid.sparse_shape(), 2);
    b3.x_conv2 = sparse::sparse_tensor(f2, g.get("x_conv2/indices"), {6, 40, 32}, 2);

    const PointFeatures o = pfe->forward(pts, b3, bev);
    const PointHeadOutput h = head->forward(o.point_features_before_fusion);
    const std::string p = mode + "/";
    EXPECT_EQ(o.point_coords.to_vector<float>(), g.get(p + "point_coords").to_vector<float>()) << "keypoints";
    EXPECT_TRUE(all_close(p + "point_features_before_fusion", o.point_features_before_fusion,
                          g.get(p + "point_features_before_fusion")));
    EXPECT_TRUE(all_close(p + "point_features", o.point_features, g.get(p + "point_features")));
    EXPECT_TRUE(all_close(p + "point_cls_preds", h.point_cls_preds, g.get(p + "point_cls_preds")));
    EXPECT_TRUE(all_close(p + "point_cls_scores", h.point_cls_scores, g.get(p + "point_cls_scores")));
    double worst = golden::max_scaled_error(o.point_features, g.get(p + "point_features"));
    if (mode == "eval") {
        std::printf("[golden] VSA + PointHeadSimple eval: max |err| / max|ref| of point_features %.2e\n", worst);
        return;
    }
    std::vector<GtBoxes> gt(2);
    for (int b = 0; b < 2; ++b) {
        gt[size_t(b)].boxes = g.get("gt/" + std::to_string(b)).to_vector<float>();
        gt[size_t(b)].labels.assign(gt[size_t(b)].boxes.size() / 7, 1);
    }
    const std::vector<int32_t> labels = head->assign_targets(o.point_coords, gt);
    std::vector<int32_t> ref_labels;
    for (int64_t v : g.get("train/point_cls_labels").to_vector<int64_t>()) ref_labels.push_back(int32_t(v));
    EXPECT_EQ(labels, ref_labels);
    const Tensor loss = head->loss(h, labels);
    EXPECT_NEAR(loss.item(), g.get("train/point_loss_cls").item(), 1e-5 * std::abs(g.get("train/point_loss_cls").item()));
    const Tensor total = loss + sum(mul(o.point_features, g.get("train/probe/point_features").to(DType::f32))) +
                         sum(mul(h.point_cls_scores, g.get("train/probe/point_cls_scores").to(DType::f32)));
    EXPECT_NEAR(total.item(), g.get("train/total").item(), 1e-4 * std::abs(g.get("train/total").item()) + 1e-5);
    backward(total);
    EXPECT_TRUE(all_close("d / d x_conv1", f1.grad(), g.get("train/grad/x_conv1")));
    EXPECT_TRUE(all_close("d / d x_conv2", f2.grad(), g.get("train/grad/x_conv2")));
    EXPECT_TRUE(all_close("d / d spatial_features", bev.grad(), g.get("train/grad/spatial_features")));
    double worst_grad = 0;
    for (const nn::NamedTensor& t : net.named_parameters()) {
        ASSERT_TRUE(t.tensor.grad().defined()) << "no gradient for " << t.name;
        const Tensor& ref = g.get("train/grad/" + t.name);
        EXPECT_TRUE(all_close("d / d " + t.name, t.tensor.grad(), ref));
        worst_grad = std::max(worst_grad, golden::max_scaled_error(t.tensor.grad(), ref));
    }
    for (const nn::NamedTensor& b : net.named_buffers()) {
        const Tensor& ref = g.get("train/after/" + b.name);
        if (b.tensor.dtype() == DType::i64) EXPECT_EQ(b.tensor.item(), ref.item()) << b.name;
        else EXPECT_TRUE(all_close(b.name + " after the step", b.tensor, ref, 1e-5, 1e-6));
    }
    std::printf("[golden] VSA + PointHeadSimple train: max |err| / max|ref|: point_features %.2e, gradients %.2e\n",
                worst, worst_grad);
}

TEST(GoldenVoxelSetAbstraction, EvalMode) { check_mode("eval"); }

TEST(GoldenVoxelSetAbstraction, TrainModeWithPointHeadLossAndGradients) { check_mode("train"); }

}  // namespace
}  // namespace lsf::det
