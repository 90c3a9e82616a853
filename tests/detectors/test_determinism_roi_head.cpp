// SECONDHead gives the same bits for any OpenMP thread count: ROI grid pooling, the shared FC and
// IoU layers forward, and the weight gradients. Its first shared FC is a K-heavy GEMM (128 ROIs x
// 128 x 256*7*7) that a single multi-threaded dnnl_sgemm computed with a thread-count dependent K
// split, which made `lsf train --threads 1` and `--threads 2` differ first in rcnn_loss_iou
// (docs/determinism.md). The fix is in lib/kernels/gemm.cpp; this is the symptom at head level.
#include <gtest/gtest.h>
#include <omp.h>

#include <cstring>
#include <vector>

#include "../test_util.h"
#include "detectors/roi_heads/second_head.h"
#include "lib/ops/ops.h"

using namespace lsf;
using namespace lsf::det;

namespace {

struct HeadRun {
    std::vector<float> pooled, iou, grad_fc0, grad_iou0;
};

// A fresh head (same seed, so the same weights and dropout masks) on the same features and ROIs.
HeadRun run_head(int threads) {
    const int prev = omp_get_max_threads();
    omp_set_num_threads(threads);
    RoiHeadConfig cfg;
    cfg.roi_grid_pool.in_channel = 256;  // sim/second_iou.yaml: K = 256 * 7 * 7 = 12544
    cfg.shared_fc = {128, 128};
    cfg.iou_fc = {128, 128};
    Rng rng(3);
    const sparse::GridInfo grid = sparse::make_grid_info({0, 0, -3, 12.8, 12.8, 1}, {0.05, 0.05, 0.1}, 8);
    SECONDHead head(cfg, grid, rng);  // a 32 x 32 map of 0.4 m BEV pixels from (0, 0)
    const Tensor features = test::randn({1, 256, 32, 32}, 7, DType::f32);
    Rois rois;
    rois.batch = 1;
    rois.num_rois = 128;
    rois.count = {128};
    rois.labels.assign(128, 1);
    rois.scores.assign(128, 0.f);
    Rng box_rng(11);
    for (int r = 0; r < 128; ++r)
        for (double v : {box_rng.uniform(1, 11), box_rng.uniform(1, 11), -1.0, 3.9, 1.6, 1.56, box_rng.uniform(-3, 3)})
            rois.boxes.push_back(float(v));
    const RoiHeadOutput o = head.forward(features, rois);
    const Tensor w = test::randn({128}, 5, DType::f32);
    backward(sum(reshape(o.rcnn_iou, {128}) * w));
    HeadRun run{o.pooled_features.to_vector<float>(), o.rcnn_iou.to_vector<float>(), {}, {}};
    for (const auto& p : head.named_parameters()) {
        if (p.name == "shared_fc_layer.0.weight") run.grad_fc0 = p.tensor.grad().to_vector<float>();
        if (p.name == "iou_layers.0.weight") run.grad_iou0 = p.tensor.grad().to_vector<float>();
    }
    omp_set_num_threads(prev);
    return run;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
    return !a.empty() && a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

}  // namespace

TEST(RoiHeadDeterminism, SameBitsForOneTwoAndThreeThreads) {
    const HeadRun one = run_head(1);
    for (int threads : {2, 3}) {
        SCOPED_TRACE(testing::Message() << "1 vs " << threads << " threads");
        const HeadRun other = run_head(threads);
        EXPECT_TRUE(same_bits(one.pooled, other.pooled)) << "pooled_features";
        EXPECT_TRUE(same_bits(one.iou, other.iou)) << "rcnn_iou";
        EXPECT_TRUE(same_bits(one.grad_fc0, other.grad_fc0)) << "shared_fc_layer.0.weight gradient";
        EXPECT_TRUE(same_bits(one.grad_iou0, other.grad_iou0)) << "iou_layers.0.weight gradient";
    }
}
