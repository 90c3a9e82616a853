// The fused inference paths of the dense BEV part against their layer-by-layer definitions:
// BaseBEVBackbone's eval / no-grad path (BN folded, one oneDNN chain in the blocked layout,
// detectors/backbones_2d/bev_fused_inference.h) vs the unfused modules, and AnchorHeadSingle's one
// GEMM over the stacked weights vs the three separate 1x1 conv2d calls (values and gradients, and
// the values of its no-autograd path).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "../test_util.h"
#include "detectors/backbones_2d/base_bev_backbone.h"
#include "detectors/dense_heads/anchor_head_single.h"
#include "lib/kernels/conv2d_chain_onednn.h"
#include "lib/kernels/conv_bn_relu_train_onednn.h"
#include "nn/layers.h"

using namespace lsf;
using namespace lsf::det;

namespace {

double max_abs(const Tensor& t) {
    Tensor d = t.to(DType::f64);
    double m = 0;
    for (int64_t i = 0; i < d.numel(); ++i) m = std::max(m, std::abs(d.data<double>()[i]));
    return m;
}

// Non-trivial BatchNorm state everywhere, so that folding it into the convs is exercised.
void randomize_bn(nn::Module& m, uint64_t seed) {
    for (const nn::NamedTensor& b : m.named_buffers()) {
        Tensor t = b.tensor;
        if (t.dtype() != DType::f32) continue;
        const bool var = b.name.find("running_var") != std::string::npos;
        Tensor r = test::randn(t.shape(), seed++, DType::f32, var ? 0.3 : 0.2);
        for (int64_t i = 0; i < t.numel(); ++i)
            t.data<float>()[i] = var ? 0.5f + std::abs(r.data<float>()[i]) : r.data<float>()[i];
    }
    for (const nn::NamedTensor& p : m.named_parameters())
        if (p.tensor.dim() == 1) {  // BN gamma / beta
            Tensor t = p.tensor;
            Tensor r = test::randn(t.shape(), seed++, DType::f32, 0.3);
            const bool gamma = p.name.find(".weight") != std::string::npos;
            for (int64_t i = 0; i < t.numel(); ++i) t.data<float>()[i] = (gamma ? 1.f : 0.f) + r.data<float>()[i];
        }
}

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

TEST(FusedBev, EvalNoGradPathEqualsUnfusedModules) {
#ifndef LSF_WITH_ONEDNN
    GTEST_SKIP() << "built without oneDNN: there is no fused path";
#endif
    Rng rng(7);
    BaseBEVBackbone bev(small_bev(), 48, rng);
    randomize_bn(bev, 100);
    bev.eval();
    const Tensor x = test::randn({2, 48, 20, 22}, 11, DType::f32);
    NoGradGuard ng;
    bev.set_fused_inference(false);
    const int plans0 = kernels::conv_chain_onednn_plan_count();
    const Backbone2dOutput ref = bev.forward(x);
    EXPECT_EQ(kernels::conv_chain_onednn_plan_count(), plans0) << "set_fused_inference(false) must not fuse";
    bev.set_fused_inference(true);
    const Backbone2dOutput got = bev.forward(x);
    EXPECT_EQ(kernels::conv_chain_onednn_plan_count(), plans0 + 1) << "the fused path did not run";
    const Backbone2dOutput again = bev.forward(x);  // plan reused, same bits
    EXPECT_EQ(kernels::conv_chain_onednn_plan_count(), plans0 + 1);
    EXPECT_EQ(test::max_abs_diff(got.spatial_features_2d, again.spatial_features_2d), 0.0);
    // Tolerance: folding moves the BN scale from after the f32 sum to the weights, and oneDNN may
    // sum the up to 64 * 9 = 576 products per output in another order: relative f32 rounding of
    // about sqrt(576) * 6e-8 per layer, compounded over 7 layers, stays well below 1e-5 of the
    // largest activation (measured: 4e-7). An error in the folding (a missed BN term) would be O(0.1).
    ASSERT_EQ(got.spatial_features_2d.shape(), (Shape{2, 64, 20, 22}));
    ASSERT_EQ(got.block_outputs.size(), 2u);
    const double scale = max_abs(ref.spatial_features_2d);
    ASSERT_GT(scale, 0.1);
    const double err = test::max_abs_diff(got.spatial_features_2d, ref.spatial_features_2d);
    std::printf("[fused bev] max |fused - unfused| / max |unfused| = %.2e\n", err / scale);
    EXPECT_LE(err, 1e-5 * scale);
    for (size_t i = 0; i < 2; ++i)
        EXPECT_LE(test::max_abs_diff(got.block_outputs[i], ref.block_outputs[i]), 1e-5 * max_abs(ref.block_outputs[i]))
            << "block " << i;
}

// The smallest |pre-ReLU value| of a training-mode forward of seq (BN on copies of the running
// statistics, so the module is not changed); x becomes seq(x).
double min_abs_pre_relu(nn::Sequential& seq, Tensor* x) {
    NoGradGuard ng;
    double m = 1e30;
    int pad = 0;
    for (size_t i = 0; i < seq.size(); ++i) {
        if (auto* z = dynamic_cast<nn::ZeroPad2d*>(&seq[i])) pad += z->padding;
        else if (auto* c = dynamic_cast<nn::Conv2d*>(&seq[i])) *x = conv2d(*x, c->weight, c->bias, c->stride, pad + c->padding), pad = 0;
        else if (auto* bn = dynamic_cast<nn::BatchNorm*>(&seq[i])) {
            Tensor rm = bn->running_mean.clone(), rv = bn->running_var.clone();
            *x = batch_norm(*x, bn->weight, bn->bias, rm, rv, true, bn->momentum, bn->eps);
            const Tensor d = x->to(DType::f64);
            for (int64_t k = 0; k < d.numel(); ++k) m = std::min(m, std::abs(d.data<double>()[k]));
        } else *x = seq[i].forward(*x);
    }
    return m;
}

// The training path (each block one autograd op with blocked activations, bev_fused_train.h) against
// the layer-by-layer ops on an identical copy: outputs, running statistics, batch counters and the
// gradients of the input and of every parameter, for input channels that fill 16-float blocks (48)
// and that do not (20). A ReLU input within f32 rounding of 0 may fall on either side in the two
// paths and legitimately change every gradient below it (by ~1e-2 relative, seen with 20 x 22
// maps): the inputs are small enough for none to be that close, which the test checks first.
TEST(FusedBev, TrainingPathEqualsUnfusedValuesStatisticsAndGradients) {
#ifndef LSF_WITH_ONEDNN
    GTEST_SKIP() << "built without oneDNN: there is no fused training path";
#else
    for (const int64_t cin : {48, 20}) {
        SCOPED_TRACE("input channels " + std::to_string(cin));
        Rng ra(21), rb(21);
        BaseBEVBackbone fused(small_bev(), cin, ra), ref(small_bev(), cin, rb);
        randomize_bn(fused, 200), randomize_bn(ref, 200);
        fused.train(), ref.train();
        ref.set_fused_training(false);
        Tensor xf = test::randn({2, cin, 8, 10}, 31, DType::f32).set_requires_grad(true);
        Tensor xr = xf.detach().clone().set_requires_grad(true);
        {
            auto* blocks = dynamic_cast<nn::ModuleList<nn::Sequential>*>(ref.children()[0].second.get());
            ASSERT_TRUE(blocks != nullptr);
            Tensor t = xf.detach();
            double m = 1e30;
            for (size_t i = 0; i < blocks->size(); ++i) m = std::min(m, min_abs_pre_relu((*blocks)[i], &t));
            ASSERT_GT(m, 1e-5) << "a ReLU input is within f32 rounding of 0: pick another input seed";
        }
        const int plans0 = kernels::conv_bn_relu_chain_plan_count();
        const Backbone2dOutput of = fused.forward(xf), orf = ref.forward(xr);
        EXPECT_GT(kernels::conv_bn_relu_chain_plan_count(), plans0) << "the fused path did not run";
        const Tensor probe = test::randn(orf.spatial_features_2d.shape(), 32, DType::f32);
        sum(mul(of.spatial_features_2d, probe)).backward();
        sum(mul(orf.spatial_features_2d, probe)).backward();
        // Tolerance: oneDNN sums the statistics and the convolutions in other orders in f32 (the ops
        // keep BN statistics in double); through 7 normalised layers that stays near 1e-6 of the
        // largest value (measured below). A wrong statistic, mask or gradient term is O(0.1).
        auto near = [](const Tensor& got, const Tensor& want, const std::string& what) {
            const double scale = max_abs(want), err = test::max_abs_diff(got, want);
            EXPECT_LE(err, 1e-4 * scale) << what << ": max |fused - unfused| " << err << " of " << scale;
            return scale > 0 ? err / scale : 0.0;
        };
        double worst = near(of.spatial_features_2d, orf.spatial_features_2d, "spatial_features_2d");
        for (size_t i = 0; i < 2; ++i)
            worst = std::max(worst, near(of.block_outputs[i], orf.block_outputs[i], "block " + std::to_string(i)));
        ASSERT_TRUE(xf.grad().defined());
        worst = std::max(worst, near(xf.grad(), xr.grad(), "input gradient"));
        const auto pf = fused.named_parameters(), pr = ref.named_parameters();
        ASSERT_EQ(pf.size(), pr.size());
        for (size_t i = 0; i < pf.size(); ++i) {
            ASSERT_TRUE(pf[i].tensor.grad().defined()) << pf[i].name;
            worst = std::max(worst, near(pf[i].tensor.grad(), pr[i].tensor.grad(), pf[i].name + " gradient"));
        }
        const auto bf = fused.named_buffers(), br = ref.named_buffers();
        ASSERT_EQ(bf.size(), br.size());
        for (size_t i = 0; i < bf.size(); ++i) {
            if (bf[i].tensor.dtype() == DType::i64) {
                EXPECT_EQ(bf[i].tensor.data<int64_t>()[0], br[i].tensor.data<int64_t>()[0]) << bf[i].name;
                EXPECT_EQ(bf[i].tensor.data<int64_t>()[0], 1) << bf[i].name;
            } else {
                worst = std::max(worst, near(bf[i].tensor, br[i].tensor, bf[i].name));
            }
        }
        std::printf("[fused bev train, %lld channels] worst max |fused - unfused| / max |unfused| = %.2e\n",
                    (long long)cin, worst);
    }
#endif
}

// Output channels that do not fill 16-float blocks: the training chain declines (no plan) and the
// block runs layer by layer, with the same values as the forced layer-by-layer path.
TEST(FusedBev, TrainingPathFallsBackForChannelsOutsideBlocks) {
    BaseBEVBackboneConfig c = small_bev();
    c.num_filters = {24, 40};
    Rng ra(22), rb(22);
    BaseBEVBackbone a(c, 16, ra), b(c, 16, rb);
    a.train(), b.train();
    b.set_fused_training(false);
    const Tensor x = test::randn({2, 16, 8, 10}, 33, DType::f32);
#ifdef LSF_WITH_ONEDNN
    const int plans0 = kernels::conv_bn_relu_chain_plan_count();
#endif
    const Backbone2dOutput oa = a.forward(x), ob = b.forward(x);
#ifdef LSF_WITH_ONEDNN
    EXPECT_EQ(kernels::conv_bn_relu_chain_plan_count(), plans0);
#endif
    EXPECT_EQ(test::max_abs_diff(oa.spatial_features_2d, ob.spatial_features_2d), 0.0);
}

TEST(FusedBev, TrainingOrRecordingUsesTheAutogradPath) {
    Rng rng(8);
    BaseBEVBackbone bev(small_bev(), 16, rng);
    bev.eval();
    Tensor x = test::randn({1, 16, 8, 8}, 12, DType::f32);
    const int plans0 = kernels::conv_chain_onednn_plan_count();
    // Grad mode on and parameters requiring grad: a backward must be recorded, so no fusion.
    Backbone2dOutput o = bev.forward(x);
    EXPECT_TRUE(o.spatial_features_2d.requires_grad());
    sum(o.spatial_features_2d).backward();
    EXPECT_TRUE(bev.named_parameters()[0].tensor.grad().defined());
    bev.train();
    NoGradGuard ng;
    o = bev.forward(x);  // training BN (batch statistics) is never folded
    EXPECT_EQ(kernels::conv_chain_onednn_plan_count(), plans0);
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
    EXPECT_LE(test::max_abs_diff(o.cls_preds, rc), 1e-5 * max_abs(rc));
    EXPECT_LE(test::max_abs_diff(o.box_preds, rb), 1e-5 * max_abs(rb));
    EXPECT_LE(test::max_abs_diff(o.dir_cls_preds, rd), 1e-5 * max_abs(rd));
    // The no-autograd path (one GEMM straight into anchor order) gives the same values.
    {
        NoGradGuard ng;
        const DenseHeadOutput e = head.forward(x.detach());
        EXPECT_LE(test::max_abs_diff(e.cls_preds, rc), 1e-5 * max_abs(rc));
        EXPECT_LE(test::max_abs_diff(e.box_preds, rb), 1e-5 * max_abs(rb));
        EXPECT_LE(test::max_abs_diff(e.dir_cls_preds, rd), 1e-5 * max_abs(rd));
    }
    // Gradients of one probe loss through both.
    const Tensor pc = test::randn(rc.shape(), 14, DType::f32), pb = test::randn(rb.shape(), 15, DType::f32),
                 pd = test::randn(rd.shape(), 16, DType::f32);
    (sum(mul(o.cls_preds, pc)) + sum(mul(o.box_preds, pb)) + sum(mul(o.dir_cls_preds, pd))).backward();
    (sum(mul(rc, pc)) + sum(mul(rb, pb)) + sum(mul(rd, pd))).backward();
    ASSERT_TRUE(x.grad().defined());
    EXPECT_LE(test::max_abs_diff(x.grad(), xr.grad()), 1e-5 * max_abs(xr.grad()));
    for (const nn::NamedTensor& p : head.named_parameters()) {
        ASSERT_TRUE(p.tensor.grad().defined()) << p.name;
        const Tensor& r = ref_p.at(p.name).grad();
        EXPECT_LE(test::max_abs_diff(p.tensor.grad(), r), 1e-5 * max_abs(r)) << p.name;
    }
}
