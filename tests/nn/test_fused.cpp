// The fused paths of nn/fused/ against their layer-by-layer definitions, on OpenPCDet
// BaseBEVBackbone's layout at reduced width: the eval / no-grad pyramid chain (BN folded, one oneDNN
// chain in the blocked layout) vs the unfused modules; the training chain (each block one autograd
// op) vs the layer-by-layer ops (values, running statistics, batch counters, every gradient); the
// fallbacks (reported once on stderr, counted in FusedPathStats) and BatchNorm::track_batch vs the
// batch_norm op's own running-statistics update; the BN folding in double vs the unfolded modules,
// the bf16 eval chain vs its arithmetic emulated in double and vs the f32 chain, and the int8 chain
// vs its quantised arithmetic (the plain reference of conv2d_chain_int8.h) and vs the f32 chain.
#include <gtest/gtest.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <cstdio>

#include "../test_util.h"
#include "lib/core/cpu_features.h"
#include "lib/kernels/bf16.h"
#include "lib/kernels/conv2d_chain_int8.h"
#include "lib/kernels/conv2d_chain_onednn.h"
#include "lib/kernels/conv_bn_relu_train_onednn.h"
#include "lib/kernels/norm_softmax_dropout.h"
#include "lib/ops/ops.h"
#include "nn/fused/pyramid.h"
#include "nn/layers.h"

using namespace lsf;
using nn::FusedSequential;

namespace {

// Non-trivial BatchNorm state everywhere, so that folding it into the convs is exercised.
void randomize_bn(nn::Module& m, uint64_t seed) {
    for (const nn::NamedTensor& b : m.named_buffers()) {
        Tensor t = b.tensor;
        if (t.dtype() == DType::i64) continue;
        const bool var = b.name.find("running_var") != std::string::npos;
        Tensor r = test::randn(t.shape(), seed++, DType::f64, var ? 0.3 : 0.2);
        for (int64_t i = 0; i < t.numel(); ++i) {
            const double v = var ? 0.5 + std::abs(r.data<double>()[i]) : r.data<double>()[i];
            if (t.dtype() == DType::f32) t.data<float>()[i] = float(v);
            else t.data<double>()[i] = v;
        }
    }
    for (const nn::NamedTensor& p : m.named_parameters())
        if (p.tensor.dim() == 1) {  // BN gamma / beta
            Tensor t = p.tensor;
            Tensor r = test::randn(t.shape(), seed++, DType::f64, 0.3);
            const double base = p.name.find(".weight") != std::string::npos ? 1.0 : 0.0;
            for (int64_t i = 0; i < t.numel(); ++i) {
                if (t.dtype() == DType::f32) t.data<float>()[i] = float(base + r.data<double>()[i]);
                else t.data<double>()[i] = base + r.data<double>()[i];
            }
        }
}

// SECOND's BaseBEVBackbone layout at reduced width, as nn modules: two levels (stride 1 and 2,
// ConvTranspose2d k = 1 and k = 2), padding from ZeroPad2d, 2 and 3 inner convs.
struct Pyramid : nn::Module {
    std::shared_ptr<nn::ModuleList<FusedSequential>> blocks, deblocks;
    bool fused_inference = true;
    nn::Precision precision = nn::Precision::f32;
    std::string label;
    Pyramid(int64_t cin, std::vector<int64_t> filters, Rng& rng, const std::string& name = "TestPyramid",
            DType dt = DType::f32)
        : nn::Module("Pyramid"), label(name) {
        blocks = register_module("blocks", std::make_shared<nn::ModuleList<FusedSequential>>());
        deblocks = register_module("deblocks", std::make_shared<nn::ModuleList<FusedSequential>>());
        const int layer_nums[2] = {2, 3}, strides[2] = {1, 2};
        for (int i = 0; i < 2; ++i) {
            const int64_t c = filters[size_t(i)];
            auto b = std::make_shared<FusedSequential>(name + ".blocks." + std::to_string(i));
            b->add(std::make_shared<nn::ZeroPad2d>(1));
            b->add(std::make_shared<nn::Conv2d>(cin, c, 3, strides[i], 0, false, rng, dt));
            b->add(std::make_shared<nn::BatchNorm2d>(c, 1e-3, 0.01, dt));
            b->add(std::make_shared<nn::ReLU>());
            for (int k = 0; k < layer_nums[i]; ++k) {
                b->add(std::make_shared<nn::Conv2d>(c, c, 3, 1, 1, false, rng, dt));
                b->add(std::make_shared<nn::BatchNorm2d>(c, 1e-3, 0.01, dt));
                b->add(std::make_shared<nn::ReLU>());
            }
            blocks->add(b);
            auto d = std::make_shared<FusedSequential>(name + ".deblocks." + std::to_string(i));
            d->add(std::make_shared<nn::ConvTranspose2d>(c, 32, strides[i], strides[i], 0, false, rng, dt));
            d->add(std::make_shared<nn::BatchNorm2d>(32, 1e-3, 0.01, dt));
            d->add(std::make_shared<nn::ReLU>());
            deblocks->add(d);
            cin = c;
        }
    }
    nn::Int8Pyramid int8;
    nn::PyramidOutput forward(const Tensor& x) {
        return nn::forward_pyramid(*blocks, *deblocks, x, fused_inference, label, precision, &int8);
    }
    void set_fused_training(bool on) {
        for (size_t i = 0; i < blocks->size(); ++i) (*blocks)[i].set_fused_training(on);
    }
};

#ifdef LSF_WITH_ONEDNN
int chain_plans() { return kernels::conv_chain_onednn_plan_count(); }
int train_plans() { return kernels::conv_bn_relu_chain_plan_count(); }
#else
int chain_plans() { return 0; }
int train_plans() { return 0; }
#endif

// How often `what` occurs in `err`.
int count_lines_with(const std::string& err, const std::string& what) {
    int n = 0;
    for (size_t p = err.find(what); p != std::string::npos; p = err.find(what, p + 1)) ++n;
    return n;
}

}  // namespace

TEST(FusedPyramid, EvalNoGradChainEqualsUnfusedModules) {
#ifndef LSF_WITH_ONEDNN
    GTEST_SKIP() << "built without oneDNN: there is no fused path";
#endif
    Rng rng(7);
    Pyramid bev(48, {32, 64}, rng);
    randomize_bn(bev, 100);
    bev.eval();
    const Tensor x = test::randn({2, 48, 20, 22}, 11, DType::f32);
    NoGradGuard ng;
    bev.fused_inference = false;
    const int plans0 = chain_plans();
    const nn::FusedPathStats s0 = nn::fused_path_stats();
    const nn::PyramidOutput ref = bev.forward(x);
    EXPECT_EQ(chain_plans(), plans0) << "fused_inference = false must not fuse";
    bev.fused_inference = true;
    const nn::PyramidOutput got = bev.forward(x);
    EXPECT_EQ(chain_plans(), plans0 + 1) << "the fused path did not run";
    const nn::PyramidOutput again = bev.forward(x);  // plan reused, same bits
    EXPECT_EQ(chain_plans(), plans0 + 1);
    const nn::FusedPathStats s1 = nn::fused_path_stats();
    EXPECT_EQ(s1.fused_inference - s0.fused_inference, 2);
    EXPECT_EQ(s1.fallback - s0.fallback, 0) << "a disabled path is not a fallback";
    EXPECT_EQ(test::max_abs_diff(got.out, again.out), 0.0);
    // Tolerance: folding moves the BN scale from after the f32 sum to the weights, and oneDNN may
    // sum the up to 64 * 9 = 576 products per output in another order: relative f32 rounding of
    // about sqrt(576) * 6e-8 per layer, compounded over 7 layers, stays well below 1e-5 of the
    // largest activation (measured: 4e-7). An error in the folding (a missed BN term) would be O(0.1).
    ASSERT_EQ(got.out.shape(), (Shape{2, 64, 20, 22}));
    ASSERT_EQ(got.block_outputs.size(), 2u);
    const double scale = test::max_abs(ref.out);
    ASSERT_GT(scale, 0.1);
    const double err = test::max_abs_diff(got.out, ref.out);
    std::printf("[fused pyramid] max |fused - unfused| / max |unfused| = %.2e\n", err / scale);
    EXPECT_LE(err, 1e-5 * scale);
    for (size_t i = 0; i < 2; ++i)
        EXPECT_LE(test::max_abs_diff(got.block_outputs[i], ref.block_outputs[i]),
                  1e-5 * test::max_abs(ref.block_outputs[i]))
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

// Training chain vs layer-by-layer ops on an identical copy, for input channels that fill 16-float
// blocks (48) and that do not (20). A ReLU input within f32 rounding of 0 may fall on either side
// in the two paths and legitimately change every gradient below it (by ~1e-2 relative, seen with
// 20 x 22 maps): the inputs are small enough for none to be that close, which the test checks first.
// This is the check of the op conv_bn_relu_chain (ops.def: by equivalence with the layer-by-layer
// conv2d and batch-norm + ReLU ops, each float64-gradchecked).
GRADCHECK_BY_EQUIVALENCE_TEST(conv_bn_relu_chain) {
#ifndef LSF_WITH_ONEDNN
    GTEST_SKIP() << "built without oneDNN: there is no fused training path";
#else
    for (const int64_t cin : {48, 20}) {
        SCOPED_TRACE("input channels " + std::to_string(cin));
        Rng ra(21), rb(21);
        Pyramid fused(cin, {32, 64}, ra), ref(cin, {32, 64}, rb);
        randomize_bn(fused, 200), randomize_bn(ref, 200);
        fused.train(), ref.train();
        ref.set_fused_training(false);
        Tensor xf = test::randn({2, cin, 8, 10}, 31, DType::f32).set_requires_grad(true);
        Tensor xr = xf.detach().clone().set_requires_grad(true);
        {
            Tensor t = xf.detach();
            double m = 1e30;
            for (size_t i = 0; i < ref.blocks->size(); ++i) m = std::min(m, min_abs_pre_relu((*ref.blocks)[i], &t));
            ASSERT_GT(m, 1e-5) << "a ReLU input is within f32 rounding of 0: pick another input seed";
        }
        const int plans0 = train_plans();
        const nn::FusedPathStats s0 = nn::fused_path_stats();
        const nn::PyramidOutput of = fused.forward(xf), orf = ref.forward(xr);
        EXPECT_GT(train_plans(), plans0) << "the fused path did not run";
        const nn::FusedPathStats s1 = nn::fused_path_stats();
        EXPECT_EQ(s1.fused_training - s0.fused_training, 2) << "one chain per block";
        EXPECT_EQ(s1.fallback - s0.fallback, 0);
        const Tensor probe = test::randn(orf.out.shape(), 32, DType::f32);
        backward(sum(mul(of.out, probe)));
        backward(sum(mul(orf.out, probe)));
        // Tolerance: oneDNN sums the statistics and the convolutions in other orders in f32 (the ops
        // keep BN statistics in double); through 7 normalised layers that stays near 1e-6 of the
        // largest value (measured below). A wrong statistic, mask or gradient term is O(0.1).
        auto near = [](const Tensor& got, const Tensor& want, const std::string& what) {
            const double scale = test::max_abs(want), err = test::max_abs_diff(got, want);
            EXPECT_LE(err, 1e-4 * scale) << what << ": max |fused - unfused| " << err << " of " << scale;
            return scale > 0 ? err / scale : 0.0;
        };
        double worst = near(of.out, orf.out, "out");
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
        std::printf("[fused train, %lld channels] worst max |fused - unfused| / max |unfused| = %.2e\n",
                    (long long)cin, worst);
    }
#endif
}

// Output channels that do not fill 16-float blocks: the training chain declines (no plan), the
// block runs layer by layer with the values of the forced layer-by-layer path, and the fallback is
// said once on stderr (per block: its label and the reason) however often it happens, and counted
// every time.
TEST(FusedSequential, TrainingFallbackIsReportedOnceAndCounted) {
    Rng ra(22), rb(22);
    Pyramid a(16, {24, 40}, ra, "FallbackPyramid"), b(16, {24, 40}, rb, "ForcedPyramid");
    a.train(), b.train();
    b.set_fused_training(false);
    const Tensor x = test::randn({2, 16, 8, 10}, 33, DType::f32);
    const int plans0 = train_plans();
    const nn::FusedPathStats s0 = nn::fused_path_stats();
    testing::internal::CaptureStderr();
    const nn::PyramidOutput oa = a.forward(x), ob = b.forward(x);
    a.forward(x);
    const std::string err = testing::internal::GetCapturedStderr();
    std::printf("[fallback messages]\n%s", err.c_str());
    const nn::FusedPathStats s1 = nn::fused_path_stats();
    EXPECT_EQ(train_plans(), plans0);
    EXPECT_EQ(test::max_abs_diff(oa.out, ob.out), 0.0);
    EXPECT_EQ(s1.fallback - s0.fallback, 4) << "2 blocks x 2 forwards (the forced path is not a fallback)";
    EXPECT_EQ(s1.fused_training - s0.fused_training, 0);
    EXPECT_EQ(count_lines_with(err, "FallbackPyramid.blocks.0: fused training path not used"), 1) << err;
    EXPECT_EQ(count_lines_with(err, "FallbackPyramid.blocks.1: fused training path not used"), 1) << err;
    EXPECT_EQ(count_lines_with(err, "ForcedPyramid"), 0) << err;
    EXPECT_EQ(count_lines_with(err, "deblocks"), 0) << "deconvolutions are not training-chain candidates: " << err;
#ifdef LSF_WITH_ONEDNN
    EXPECT_EQ(count_lines_with(err, "(Conv2d 16 -> 24): output channels not a multiple of 16"), 1) << err;
#else
    EXPECT_EQ(count_lines_with(err, "built without oneDNN"), 2) << err;
#endif
}

// f64 parameters: the eval chain (f32 only) declines, says so once, counts each time, and the
// result is the layer-by-layer one.
TEST(FusedPyramid, EvalFallbackIsReportedOnceAndCounted) {
    Rng ra(23), rb(23);
    Pyramid a(16, {16, 32}, ra, "F64Pyramid", DType::f64), b(16, {16, 32}, rb, "F64Forced", DType::f64);
    a.eval(), b.eval();
    b.fused_inference = false;
    NoGradGuard ng;
    const Tensor x = test::randn({1, 16, 8, 8}, 34, DType::f64);
    const int plans0 = chain_plans();
    const nn::FusedPathStats s0 = nn::fused_path_stats();
    testing::internal::CaptureStderr();
    const nn::PyramidOutput oa = a.forward(x), ob = b.forward(x);
    a.forward(x);
    const std::string err = testing::internal::GetCapturedStderr();
    const nn::FusedPathStats s1 = nn::fused_path_stats();
    EXPECT_EQ(chain_plans(), plans0);
    EXPECT_EQ(test::max_abs_diff(oa.out, ob.out), 0.0);
    EXPECT_EQ(s1.fallback - s0.fallback, 2);
    EXPECT_EQ(s1.fused_inference - s0.fused_inference, 0);
    EXPECT_EQ(count_lines_with(err, "F64Pyramid: fused inference path not used"), 1) << err;
    EXPECT_EQ(count_lines_with(err, "F64Forced"), 0) << err;
#ifdef LSF_WITH_ONEDNN
    EXPECT_EQ(count_lines_with(err, "input f64(1, 16, 8, 8) is not (B, C, H, W) f32"), 1) << err;
#endif
}

TEST(FusedPyramid, TrainingOrRecordingUsesTheAutogradPath) {
    Rng rng(8);
    Pyramid bev(16, {32, 64}, rng);
    bev.eval();
    Tensor x = test::randn({1, 16, 8, 8}, 12, DType::f32);
    const int plans0 = chain_plans();
    const nn::FusedPathStats s0 = nn::fused_path_stats();
    // Grad mode on and parameters requiring grad: a backward must be recorded, so no fusion.
    nn::PyramidOutput o = bev.forward(x);
    EXPECT_TRUE(o.out.requires_grad());
    backward(sum(o.out));
    EXPECT_TRUE(bev.named_parameters()[0].tensor.grad().defined());
    bev.train();
    NoGradGuard ng;
    o = bev.forward(x);  // training BN (batch statistics) is never folded
    EXPECT_EQ(chain_plans(), plans0);
    const nn::FusedPathStats s1 = nn::fused_path_stats();
    EXPECT_EQ(s1.fused_inference - s0.fused_inference, 0);
    EXPECT_EQ(s1.fallback - s0.fallback, 0) << "recording / training is the mode, not a fallback";
}

// BatchNorm::track_batch with a fused kernel's statistics moves the running estimates exactly as
// the batch_norm op does (same bits) and counts the batch once; eval mode changes nothing.
TEST(FusedSequential, TrackBatchIsTheBatchNormOpsUpdate) {
    nn::BatchNorm2d a(5), b(5);
    randomize_bn(a, 300), randomize_bn(b, 300);
    const Tensor x = test::randn({3, 5, 4, 6}, 35, DType::f32);
    Tensor y = batch_norm(x, a.weight, a.bias, a.running_mean, a.running_var, true, a.momentum, a.eps);
    std::vector<double> mean(5), var(5);
    kernels::bn_stats(x.data<float>(), 3, 5, 24, mean.data(), var.data());
    const Tensor rv0 = b.running_var.clone();
    b.track_batch(mean, var, 3 * 24);
    EXPECT_GT(test::max_abs_diff(rv0, b.running_var), 1e-4) << "the update did something";
    EXPECT_EQ(test::max_abs_diff(a.running_mean, b.running_mean), 0.0);
    EXPECT_EQ(test::max_abs_diff(a.running_var, b.running_var), 0.0);
    EXPECT_EQ(b.num_batches_tracked.data<int64_t>()[0], 1);
    b.eval();
    const Tensor before = b.running_mean.clone();
    b.track_batch(mean, var, 3 * 24);
    b.track_batch();
    EXPECT_EQ(test::max_abs_diff(before, b.running_mean), 0.0);
    EXPECT_EQ(b.num_batches_tracked.data<int64_t>()[0], 1);
}

// ---- bf16 inference (docs/performance.md, "bf16 inference") ----

namespace {

// t (any float dtype) -> f64, each value rounded to bf16 first when `bf16`.
Tensor to_f64_rounded(const Tensor& t, bool bf16) {
    const Tensor f = t.to(DType::f32);
    Tensor r = Tensor::empty(t.shape(), DType::f64);
    for (int64_t i = 0; i < t.numel(); ++i) {
        const float v = f.data<float>()[i];
        r.data<double>()[i] = bf16 ? kernels::bf16_to_f32(kernels::f32_to_bf16_ref(v)) : double(v);
    }
    return r;
}

// One [ZeroPad2d] conv BN [ReLU] group in double, BN folded as the chain folds it (f32 scale
// gamma / sqrt(var + eps) multiplied into the f32 weights, f32 bias), the folded weights rounded to
// bf16 when `bf16`; x f64. An independent composition of the f64 reference ops.
Tensor folded_group_ref(const nn::ConvBnGroup& g, const Tensor& x, bool bf16) {
    const Tensor& w = g.conv ? g.conv->weight : g.deconv->weight;
    const int64_t co = g.conv ? w.size(0) : w.size(1), per = w.numel() / (g.conv ? co : w.size(0) * co);
    const float *gm = g.bn->weight.data<float>(), *be = g.bn->bias.data<float>();
    const float *rm = g.bn->running_mean.data<float>(), *rv = g.bn->running_var.data<float>();
    std::vector<float> scale(static_cast<size_t>(co));
    Tensor bias = Tensor::empty({co}, DType::f64);
    for (int64_t o = 0; o < co; ++o) {
        const double sc = double(gm[o]) / std::sqrt(double(rv[o]) + g.bn->eps);
        scale[size_t(o)] = float(sc);
        bias.data<double>()[o] = double(float(double(be[o]) - double(rm[o]) * sc));
    }
    Tensor ws = Tensor::empty(w.shape(), DType::f32);  // w * scale[output channel] in f32
    for (int64_t i = 0; i < w.numel(); ++i) {
        const int64_t o = g.conv ? i / per : (i / per) % co;
        ws.data<float>()[i] = w.data<float>()[i] * scale[size_t(o)];
    }
    const Tensor wd = to_f64_rounded(ws, bf16);
    Tensor y = g.conv ? conv2d(x, wd, bias, g.conv->stride, g.pad + g.conv->padding)
                      : conv_transpose2d(x, wd, bias, g.deconv->stride, 0);
    return g.relu ? relu(y) : y;
}

// The pyramid in double from the module parameters. bf16: the chain's roundings (input, folded
// weights and every block layer's output rounded to bf16; deblock outputs f32).
nn::PyramidOutput pyramid_ref(Pyramid& p, const Tensor& x, bool bf16) {
    nn::PyramidOutput out;
    std::vector<Tensor> ups;
    Tensor h = to_f64_rounded(x, bf16);
    for (size_t i = 0; i < p.blocks->size(); ++i) {
        std::vector<nn::ConvBnGroup> gs, ds;
        EXPECT_TRUE(nn::conv_bn_groups((*p.blocks)[i], &gs) && nn::conv_bn_groups((*p.deblocks)[i], &ds));
        for (const nn::ConvBnGroup& g : gs) h = to_f64_rounded(folded_group_ref(g, h, bf16), bf16);
        out.block_outputs.push_back(h);
        ups.push_back(to_f64_rounded(folded_group_ref(ds.at(0), h, bf16), false));
    }
    out.out = concat(ups, 1);
    return out;
}

}  // namespace

// The BN folding itself: the folded composition in double (no bf16 rounding) equals the unfolded f32
// modules (conv, then BatchNorm in eval mode, then ReLU) to f32 rounding. This is also the oracle's
// own check for the bf16 test below.
TEST(FusedPyramid, FoldedBatchNormEqualsUnfoldedModules) {
    Rng rng(8);
    Pyramid bev(48, {32, 64}, rng);
    randomize_bn(bev, 300);
    bev.eval();
    bev.fused_inference = false;
    const Tensor x = test::randn({1, 48, 18, 20}, 13, DType::f32);
    NoGradGuard ng;
    const nn::PyramidOutput unfolded = bev.forward(x), folded = pyramid_ref(bev, x, false);
    const double scale = test::max_abs(unfolded.out), err = test::max_abs_diff(folded.out, unfolded.out);
    std::printf("[folded BN] max |folded f64 - unfolded f32| / max = %.2e\n", err / scale);
    ASSERT_GT(scale, 0.1);
    EXPECT_LE(err, 1e-5 * scale);
}

// The bf16 eval chain against (1) the same arithmetic emulated in double (bf16 roundings at the
// chain's points, exact sums): the difference is f32 accumulation plus a possible one-ulp flip of
// an intermediate bf16 rounding, bounded here by 1e-4 of the output scale (measured 9e-8); a missed
// rounding point, a wrong weight layout or a lost BN term would be far larger; and (2) the f32
// chain, within the stated bf16 tolerance: 2e-2 of the output scale over 7 layers (measured 2.6e-3).
TEST(FusedPyramid, Bf16ChainEqualsBf16ReferenceAndF32WithinTolerance) {
#ifndef LSF_WITH_ONEDNN
    GTEST_SKIP() << "built without oneDNN: there is no bf16 path";
#endif
    if (!cpu_has_avx512_bf16()) GTEST_SKIP() << "no AVX512_BF16 on this CPU";
    Rng rng(9);
    Pyramid bev(48, {32, 64}, rng);
    randomize_bn(bev, 400);
    bev.eval();
    const Tensor x = test::randn({2, 48, 20, 22}, 17, DType::f32);
    NoGradGuard ng;
    const nn::PyramidOutput f32 = bev.forward(x);
    bev.precision = nn::Precision::bf16;
    const nn::PyramidOutput bf = bev.forward(x);
    const nn::PyramidOutput emu = pyramid_ref(bev, x, true);
    ASSERT_EQ(bf.out.shape(), f32.out.shape());
    ASSERT_EQ(bf.out.dtype(), DType::f32);
    const double scale = test::max_abs(f32.out);
    ASSERT_GT(scale, 0.1);
    const double e_emu = test::max_abs_diff(bf.out, emu.out), e_f32 = test::max_abs_diff(bf.out, f32.out);
    std::printf("[bf16 pyramid] max |bf16 - emulated bf16| / max = %.2e, max |bf16 - f32| / max = %.2e\n",
                e_emu / scale, e_f32 / scale);
    EXPECT_LE(e_emu, 1e-4 * scale);
    EXPECT_LE(e_f32, 2e-2 * scale);
    EXPECT_GT(e_f32, 10 * e_emu) << "the bf16 chain looks like f32";
    for (size_t i = 0; i < 2; ++i)
        EXPECT_LE(test::max_abs_diff(bf.block_outputs[i], emu.block_outputs[i]),
                  1e-4 * test::max_abs(emu.block_outputs[i])) << "block " << i;
    // Training mode (or recording) ignores the bf16 setting: the f32 autograd path runs.
    bev.train();
    const nn::PyramidOutput tr = bev.forward(x);
    bev.precision = nn::Precision::f32;
    const nn::PyramidOutput tr32 = bev.forward(x);
    EXPECT_EQ(test::max_abs_diff(tr.out, tr32.out), 0.0);
}

#ifdef LSF_WITH_ONEDNN
// The quantisation helpers on hand values: round half to even, saturation, symmetric s8 rows.
TEST(Int8Chain, QuantisationHelpersOnHandValues) {
    EXPECT_EQ(kernels::quantize_u8(2.5f, 1.f), 2);   // half to even
    EXPECT_EQ(kernels::quantize_u8(3.5f, 1.f), 4);
    EXPECT_EQ(kernels::quantize_u8(0.49f, 1.f), 0);
    EXPECT_EQ(kernels::quantize_u8(-3.f, 1.f), 0);   // saturated
    EXPECT_EQ(kernels::quantize_u8(255.4f, 1.f), 255);
    EXPECT_EQ(kernels::quantize_u8(1e9f, 1.f), 255);
    EXPECT_EQ(kernels::quantize_u8(1.f, 100.f), 100);
    const float w[6] = {1.27f, -0.635f, 0.f, 0.f, 0.f, 0.f};
    int8_t q[6];
    float step[2];
    kernels::quantize_rows_s8(w, 2, 3, q, step);
    EXPECT_FLOAT_EQ(step[0], 0.01f);
    EXPECT_EQ(step[1], 1.f);  // a zero row
    EXPECT_EQ(q[0], 127);
    EXPECT_EQ(q[1], -64);     // -63.5 -> -64 (half to even)
    EXPECT_EQ(q[2], 0);
    EXPECT_EQ(q[3], 0);
}
#endif

// Calibrated, the int8 chain against (1) its quantised arithmetic run by the plain reference
// (integer accumulation, the same float steps, bias, scales and roundings): equal bit for bit, every
// output and every block output (measured: all equal; a rounding done in another order would flip
// single u8 quanta); (2) the f32 chain, within the stated int8 tolerance: 2e-2 of the output scale
// over 7 quantised layers (measured 5.0e-3); (3) the calibration is deterministic: the same ranges
// for the frames in another order and on one thread.
TEST(FusedPyramid, Int8ChainEqualsInt8ReferenceAndF32WithinTolerance) {
#ifndef LSF_WITH_ONEDNN
    GTEST_SKIP() << "built without oneDNN: there is no int8 path";
#endif
    if (!cpu_has_avx512_vnni()) GTEST_SKIP() << "no AVX512_VNNI on this CPU";
    Rng rng(19);
    Pyramid bev(48, {32, 64}, rng, "Int8Pyramid");
    randomize_bn(bev, 500);
    bev.eval();
    // Post-ReLU-like inputs (>= 0, a third of them zero), as HeightCompression's output.
    auto frame = [](uint64_t seed) {
        Tensor x = test::randn({1, 48, 20, 22}, seed, DType::f32);
        for (int64_t i = 0; i < x.numel(); ++i) x.data<float>()[i] = std::max(0.f, x.data<float>()[i] + 0.4f);
        return x;
    };
    const Tensor x = frame(21);
    NoGradGuard ng;
    EXPECT_THROW({ bev.precision = nn::Precision::int8; bev.forward(x); }, Error) << "int8 without a calibration";
    bev.precision = nn::Precision::f32;
    std::vector<Tensor> calib{frame(31), frame(32), frame(33)};
    auto calibrate = [&](const std::vector<int>& order) {
        bev.int8.begin_calibration();
        for (int i : order) bev.forward(calib[size_t(i)]);
        bev.int8.end_calibration();
        return bev.int8.calibration();
    };
    const nn::Int8Calibration c1 = calibrate({0, 1, 2});
    const nn::Int8Calibration c2 = calibrate({2, 0, 1});
#ifdef _OPENMP
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
#endif
    const nn::Int8Calibration c3 = calibrate({1, 2, 0});
#ifdef _OPENMP
    omp_set_num_threads(threads);
#endif
    ASSERT_EQ(c1.act_max.size(), size_t(1 + 3 + 4));  // the input, then 3 + 4 block convs
    EXPECT_EQ(c1.frames, 3);
    EXPECT_EQ(c1.act_max, c2.act_max);
    EXPECT_EQ(c1.act_max, c3.act_max);
    EXPECT_EQ(c1.input_min, 0.f);
    bev.int8.set_calibration(c1, "Int8Pyramid");

    const nn::PyramidOutput f32 = bev.forward(x);
    bev.precision = nn::Precision::int8;
    const nn::PyramidOutput q = bev.forward(x);
    for (const std::string& impl : bev.int8.implementations())
        EXPECT_EQ(impl.rfind("ref", 0), std::string::npos) << impl;
    std::printf("[int8 pyramid] oneDNN implementations: %s ...\n", bev.int8.implementations().at(0).c_str());
    nn::PyramidOutput ref;
    ASSERT_EQ(bev.int8.run_reference(*bev.blocks, *bev.deblocks, x, &ref), "");
    ASSERT_EQ(q.out.shape(), f32.out.shape());
    ASSERT_EQ(q.out.dtype(), DType::f32);
    const double scale = test::max_abs(f32.out);
    ASSERT_GT(scale, 0.1);
    int64_t differ = 0;
    for (int64_t i = 0; i < q.out.numel(); ++i) differ += q.out.data<float>()[i] != ref.out.data<float>()[i];
    const double e_ref = test::max_abs_diff(q.out, ref.out), e_f32 = test::max_abs_diff(q.out, f32.out);
    std::printf("[int8 pyramid] %lld of %lld outputs differ from the reference (max %.2e of the output scale); "
                "max |int8 - f32| / max = %.2e\n", (long long)differ, (long long)q.out.numel(), e_ref / scale,
                e_f32 / scale);
    EXPECT_EQ(differ, 0);
    EXPECT_EQ(e_ref, 0.0);
    EXPECT_LE(e_f32, 2e-2 * scale);
    EXPECT_GT(e_f32, 1e-4 * scale) << "the int8 chain looks like f32";
    for (size_t i = 0; i < 2; ++i) {
        int64_t d = 0;
        for (int64_t k = 0; k < q.block_outputs[i].numel(); ++k)
            d += q.block_outputs[i].data<float>()[k] != ref.block_outputs[i].data<float>()[k];
        EXPECT_EQ(d, 0) << "block " << i;
    }
    // Training mode (or recording) ignores the int8 setting: the f32 autograd path runs.
    bev.train();
    const nn::PyramidOutput tr = bev.forward(x);
    bev.precision = nn::Precision::f32;
    const nn::PyramidOutput tr32 = bev.forward(x);
    EXPECT_EQ(test::max_abs_diff(tr.out, tr32.out), 0.0);
}

// The same bit-for-bit agreement on a batch of 2 and channel counts that are not multiples of 16
// (40 -> 24, 48; oneDNN pads its blocked weights), calibrated on the batch itself.
TEST(FusedPyramid, Int8ChainEqualsReferenceOnABatchAndOddChannels) {
#ifndef LSF_WITH_ONEDNN
    GTEST_SKIP() << "built without oneDNN: there is no int8 path";
#endif
    if (!cpu_has_avx512_vnni()) GTEST_SKIP() << "no AVX512_VNNI on this CPU";
    Rng rng(23);
    Pyramid bev(40, {24, 48}, rng, "Int8PyramidOdd");
    randomize_bn(bev, 600);
    bev.eval();
    Tensor x = test::randn({2, 40, 16, 18}, 41, DType::f32);
    for (int64_t i = 0; i < x.numel(); ++i) x.data<float>()[i] = std::max(0.f, x.data<float>()[i]);
    NoGradGuard ng;
    bev.int8.begin_calibration();
    const nn::PyramidOutput f32 = bev.forward(x);
    bev.int8.end_calibration();
    EXPECT_EQ(bev.int8.calibration().frames, 2);
    bev.int8.set_calibration(nn::Int8Calibration(bev.int8.calibration()), "Int8PyramidOdd");
    bev.precision = nn::Precision::int8;
    const nn::PyramidOutput q = bev.forward(x);
    nn::PyramidOutput ref;
    ASSERT_EQ(bev.int8.run_reference(*bev.blocks, *bev.deblocks, x, &ref), "");
    ASSERT_EQ(q.out.shape(), ref.out.shape());
    EXPECT_EQ(test::max_abs_diff(q.out, ref.out), 0.0);
    for (size_t i = 0; i < 2; ++i) EXPECT_EQ(test::max_abs_diff(q.block_outputs[i], ref.block_outputs[i]), 0.0) << i;
    const double scale = test::max_abs(f32.out), e = test::max_abs_diff(q.out, f32.out);
    std::printf("[int8 pyramid, batch 2, odd channels] max |int8 - f32| / max = %.2e\n", e / scale);
    EXPECT_LE(e, 2e-2 * scale);
}
