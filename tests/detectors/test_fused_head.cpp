// BaseBEVBackbone's use of the fused paths of nn/fused/ (which tests/nn/test_fused.cpp checks
// against their layer-by-layer definitions), and AnchorHeadSingle's one GEMM over the stacked
// weights vs the three separate 1x1 conv2d calls (values and gradients, and the values of its
// no-autograd path).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "../test_util.h"
#include "detectors/backbones_2d/base_bev_backbone.h"
#include "detectors/dense_heads/anchor_head_single.h"
#include "nn/fused/fused_sequential.h"
#include "nn/layers.h"

using namespace lsf;
using namespace lsf::det;

namespace {

// SECOND's BaseBEVBackbone layout at reduced width: two levels (stride 1 and 2, ConvTranspose2d
// k = 1 and k = 2), padding from ZeroPad2d, 2 and 3 inner convs.
BaseBEVBackboneConfig small_bev() {
    BaseBEVBackboneConfig c;
    c.layer_nums = {2, 3};
    c.layer_strides = {1, 2};
    c.num_filters = {32, 64};
    c.upsample_strides = {1, 2};
    c.num_upsample_filters = {32, 32};
    return c;
}

}  // namespace

// BaseBEVBackbone is composed of nn/fused/ modules: its eval / no-grad forward is one fused
// inference chain, its training forward one fused training chain per block, and the switches force
// the layer-by-layer path (the fused paths themselves: tests/nn/test_fused.cpp).
TEST(FusedBev, BaseBEVBackboneTakesTheFusedPaths) {
    Rng rng(7);
    BaseBEVBackbone bev(small_bev(), 48, rng);
    const Tensor x = test::randn({2, 48, 12, 14}, 11, DType::f32);
    const nn::FusedPathStats s0 = nn::fused_path_stats();
    {
        bev.eval();
        NoGradGuard ng;
        bev.set_fused_inference(false);
        const Backbone2dOutput ref = bev.forward(x);
        bev.set_fused_inference(true);
        const Backbone2dOutput got = bev.forward(x);
        ASSERT_EQ(got.spatial_features_2d.shape(), (Shape{2, 64, 12, 14}));
        EXPECT_LE(test::max_abs_diff(got.spatial_features_2d, ref.spatial_features_2d),
                  1e-5 * test::max_abs(ref.spatial_features_2d));
    }
    bev.train();
    bev.set_fused_training(false);
    bev.forward(x);
    bev.set_fused_training(true);
    bev.forward(x);
    const nn::FusedPathStats s1 = nn::fused_path_stats();
#ifdef LSF_WITH_ONEDNN
    EXPECT_EQ(s1.fused_inference - s0.fused_inference, 1);
    EXPECT_EQ(s1.fused_training - s0.fused_training, 2);
    EXPECT_EQ(s1.fallback - s0.fallback, 0);
#else
    EXPECT_EQ(s1.fallback - s0.fallback, 3);  // one eval forward + two blocks
#endif
}

TEST(FusedHead, OneGemmEqualsThreeConvsValuesAndGradients) {
    AnchorHeadConfig hc;
    hc.anchor_generator_config.clear();
    for (const char* cls : {"Car", "Pedestrian"}) {
        AnchorGeneratorConfig a;
        a.class_name = cls;
        a.anchor_sizes = {{3.9, 1.6, 1.56}};
        a.anchor_rotations = {0, 1.57};
        a.anchor_bottom_heights = {-1.78};
        a.feature_map_stride = 8;
        hc.anchor_generator_config.push_back(a);
    }
    // 192 x 192 voxels -> a 24 x 24 map: 576 pixels = one full 512-pixel tile of the no-grad kernel + a tail.
    const sparse::GridInfo grid = sparse::make_grid_info({0, -9.6, -3, 19.2, 9.6, 1}, {0.1, 0.1, 0.1}, 8);
    Rng rng(9);
    AnchorHeadSingle head(hc, {"Car", "Pedestrian"}, 40, grid, rng);
    for (const nn::NamedTensor& p : head.named_parameters()) {  // larger weights than the init
        Tensor t = p.tensor, r = test::randn(t.shape(), 30 + uint64_t(t.numel()), DType::f32, 0.2);
        std::copy(r.data<float>(), r.data<float>() + r.numel(), t.data<float>());
    }
    const int64_t B = 2, N = 24 * 24 * 4;
    Tensor x = test::randn({B, 40, 24, 24}, 13, DType::f32);
    x.set_requires_grad(true);
    const DenseHeadOutput o = head.forward(x);
    ASSERT_EQ(o.cls_preds.shape(), (Shape{B, N, 2}));
    ASSERT_EQ(o.box_preds.shape(), (Shape{B, N, 7}));
    ASSERT_EQ(o.dir_cls_preds.shape(), (Shape{B, N, 2}));
    // The reference: OpenPCDet's three convs on leaf copies of the parameters.
    std::map<std::string, Tensor> ref_p;
    for (const nn::NamedTensor& p : head.named_parameters()) ref_p[p.name] = p.tensor.clone().set_requires_grad(true);
    Tensor xr = x.detach().clone().set_requires_grad(true);
    auto conv = [&](const std::string& n, int64_t per) {  // (B, A*per, H, W) -> (B, N, per)
        Tensor y = conv2d(xr, ref_p.at(n + ".weight"), ref_p.at(n + ".bias"), 1, 0);
        return reshape(permute(y, {0, 2, 3, 1}), {B, N, per});
    };
    const Tensor rc = conv("conv_cls", 2), rb = conv("conv_box", 7), rd = conv("conv_dir_cls", 2);
    // Same products, summed over 40 channels by another f32 GEMM: 1e-5 relative is ~20 ulps of slack.
    EXPECT_LE(test::max_abs_diff(o.cls_preds, rc), 1e-5 * test::max_abs(rc));
    EXPECT_LE(test::max_abs_diff(o.box_preds, rb), 1e-5 * test::max_abs(rb));
    EXPECT_LE(test::max_abs_diff(o.dir_cls_preds, rd), 1e-5 * test::max_abs(rd));
    // The no-autograd path (one GEMM straight into anchor order) gives the same values.
    {
        NoGradGuard ng;
        const DenseHeadOutput e = head.forward(x.detach());
        EXPECT_LE(test::max_abs_diff(e.cls_preds, rc), 1e-5 * test::max_abs(rc));
        EXPECT_LE(test::max_abs_diff(e.box_preds, rb), 1e-5 * test::max_abs(rb));
        EXPECT_LE(test::max_abs_diff(e.dir_cls_preds, rd), 1e-5 * test::max_abs(rd));
    }
    // Gradients of one probe loss through both.
    const Tensor pc = test::randn(rc.shape(), 14, DType::f32), pb = test::randn(rb.shape(), 15, DType::f32),
                 pd = test::randn(rd.shape(), 16, DType::f32);
    backward(sum(mul(o.cls_preds, pc)) + sum(mul(o.box_preds, pb)) + sum(mul(o.dir_cls_preds, pd)));
    backward(sum(mul(rc, pc)) + sum(mul(rb, pb)) + sum(mul(rd, pd)));
    ASSERT_TRUE(x.grad().defined());
    EXPECT_LE(test::max_abs_diff(x.grad(), xr.grad()), 1e-5 * test::max_abs(xr.grad()));
    for (const nn::NamedTensor& p : head.named_parameters()) {
        ASSERT_TRUE(p.tensor.grad().defined()) << p.name;
        const Tensor& r = ref_p.at(p.name).grad();
        EXPECT_LE(test::max_abs_diff(p.tensor.grad(), r), 1e-5 * test::max_abs(r)) << p.name;
    }
}
