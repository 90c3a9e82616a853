// Golden test of SECONDHead (SECOND-IoU's IoU head, ST3D pcdet/models/roi_heads/second_head.py;
// docs/detectors.md) against PyTorch (tools/record_golden.py, section "SECONDHead"): BEV ROI grid
// pooling (torch's affine_grid + grid_sample, align_corners True, zeros outside) of a 4-channel
// 16 x 16 map, shared_fc_layer [16, 16] and iou_layers [8, 8] -> 1 with seeded weights, the
// rcnn_loss_iou (BCE with logits, ignored labels -1), in train and eval mode: outputs, parameter
// gradients of rcnn_loss_iou + sum(shared_features * probe), and BatchNorm1d running statistics.
#include <gtest/gtest.h>

#include <cstdio>

#include "detectors/roi_heads/second_head.h"
#include "lib/ops/ops.h"
#include "nn/checkpoint.h"
#include "tests/golden/golden_load.h"

namespace lsf::det {
namespace {

using golden::all_close;
using golden::golden_file;
using golden::GoldenFile;

void check_second_head(const std::string& mode) {
    const GoldenFile& g = golden_file();
    const std::vector<int> c = g.ints("roi/cfg");  // C, H, W, GRID_SIZE, DOWNSAMPLE_RATIO, R
    RoiHeadConfig sc;
    sc.shared_fc = g.ints("roi/cfg/SHARED_FC");
    sc.iou_fc = g.ints("roi/cfg/IOU_FC");
    sc.dp_ratio = 0.0;
    sc.roi_grid_pool.in_channel = c[0];
    sc.roi_grid_pool.grid_size = c[3];
    sc.roi_grid_pool.downsample_ratio = c[4];
    const double half_h = 0.8 * c[1] / 2;  // the same 0.1 m voxels and stride 8 as the BEV golden
    const sparse::GridInfo grid =
        sparse::make_grid_info({0.0, -half_h, -3, 0.8 * c[2], half_h, 1}, {0.1, 0.1, 0.1}, c[4]);
    Rng rng(2);
    nn::Module net("Net");
    auto head = net.register_module("roi_head", std::make_shared<SECONDHead>(sc, grid, rng));
    nn::load_state_dict(net, g.with_prefix("roi/init/"), /*strict=*/true, g.path() + " roi/init/");
    net.train(mode == "train");

    const Tensor& boxes = g.get("roi/rois");  // (B, R, 7)
    Rois rois;
    rois.batch = boxes.size(0);
    rois.num_rois = boxes.size(1);
    rois.boxes = boxes.to_vector<float>();
    rois.scores.assign(size_t(rois.batch * rois.num_rois), 0.f);
    rois.labels.assign(size_t(rois.batch * rois.num_rois), 1);
    rois.count.assign(size_t(rois.batch), rois.num_rois);
    RoiTargets targets;
    targets.cls_labels = g.get("roi/labels").to_vector<float>();

    RoiHeadOutput o = head->forward(g.get("roi/features"), rois);
    Tensor loss_iou = head->loss(o, targets);
    const Tensor& probe = g.get("roi/probe/shared_features");  // (n, C, 1) as ST3D's Conv1d layout
    Tensor total = loss_iou + sum(mul(o.shared_features, reshape(probe, o.shared_features.shape())));
    backward(total);

    const std::string p = "roi/" + mode + "/";
    EXPECT_NEAR(loss_iou.item(), g.get(p + "rcnn_loss_iou").item(), 1e-5 * std::abs(g.get(p + "rcnn_loss_iou").item()));
    EXPECT_NEAR(total.item(), g.get(p + "total").item(), 1e-4 * std::abs(g.get(p + "total").item()) + 1e-5);
    EXPECT_TRUE(all_close(mode + " pooled_features", o.pooled_features, g.get(p + "out/pooled_features")));
    const Tensor& ref_shared = g.get(p + "out/shared_features");
    EXPECT_TRUE(all_close(mode + " shared_features", o.shared_features, reshape(ref_shared, o.shared_features.shape())));
    EXPECT_TRUE(all_close(mode + " rcnn_iou", o.rcnn_iou, g.get(p + "out/rcnn_iou")));
    double worst = std::max(golden::max_scaled_error(o.pooled_features, g.get(p + "out/pooled_features")),
                            golden::max_scaled_error(o.rcnn_iou, g.get(p + "out/rcnn_iou")));
    double worst_grad = 0;
    for (const nn::NamedTensor& t : net.named_parameters()) {
        ASSERT_TRUE(t.tensor.grad().defined()) << mode << ": no gradient for " << t.name;
        const Tensor& ref = g.get(p + "grad/" + t.name);
        EXPECT_TRUE(all_close(mode + " d loss / d " + t.name, t.tensor.grad(), ref));
        worst_grad = std::max(worst_grad, golden::max_scaled_error(t.tensor.grad(), ref));
    }
    for (const nn::NamedTensor& b : net.named_buffers()) {
        const Tensor& ref = mode == "train" ? g.get("roi/train/state/" + b.name) : g.get("roi/init/" + b.name);
        if (b.tensor.dtype() == DType::i64)
            EXPECT_EQ(b.tensor.item(), ref.item()) << mode << " " << b.name;
        else
            EXPECT_TRUE(all_close(mode + " " + b.name + " after the step", b.tensor, ref, 1e-5, 1e-6));
    }
    std::printf("[golden] SECONDHead %s: max |err| / max|ref|: outputs %.2e, gradients %.2e\n", mode.c_str(), worst,
                worst_grad);
}

TEST(GoldenSecondHead, TrainMode) { check_second_head("train"); }

TEST(GoldenSecondHead, EvalMode) { check_second_head("eval"); }

}  // namespace
}  // namespace lsf::det
