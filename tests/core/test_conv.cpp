// conv2d / conv_transpose2d: float64 gradient checks (reference kernels), the reference against
// textbook loops written here, and the oneDNN kernels against the reference (forward, backward
// data, backward weights + bias) over strides, paddings, odd sizes and channels not a multiple of 16.
#include "lib/kernels/conv2d_onednn.h"
#include "lib/kernels/conv2d_ref.h"
#include "tests/test_util.h"

using namespace lsf;
using test::gradcheck;
using test::randn;
using V = std::vector<Tensor>;

GRADCHECK_TEST(conv2d) {
    gradcheck("conv2d", [](const V& v) { return conv2d(v[0], v[1], v[2], 1, 1); },
              {randn({2, 3, 5, 4}, 1), randn({4, 3, 3, 3}, 2), randn({4}, 3)});
    gradcheck("conv2d", [](const V& v) { return conv2d(v[0], v[1], Tensor(), 2, 1); },
              {randn({1, 2, 6, 5}, 4), randn({3, 2, 2, 3}, 5)});
}

GRADCHECK_TEST(conv_transpose2d) {
    gradcheck("conv_transpose2d", [](const V& v) { return conv_transpose2d(v[0], v[1], v[2], 2, 0); },
              {randn({2, 3, 3, 2}, 1), randn({3, 2, 2, 2}, 2), randn({2}, 3)});
    gradcheck("conv_transpose2d", [](const V& v) { return conv_transpose2d(v[0], v[1], Tensor(), 2, 1); },
              {randn({1, 2, 3, 3}, 4), randn({2, 3, 3, 3}, 5)});
}

namespace {
// Textbook conv2d (f64): y[n,o,h,w] = b[o] + sum x[n,c,h*s-p+i,w*s-p+j] w[o,c,i,j].
Tensor naive_conv(const Tensor& x, const Tensor& w, const Tensor& b, int s, int p) {
    const int64_t B = x.size(0), C = x.size(1), H = x.size(2), W = x.size(3), O = w.size(0), kh = w.size(2), kw = w.size(3);
    const int64_t Ho = (H + 2 * p - kh) / s + 1, Wo = (W + 2 * p - kw) / s + 1;
    Tensor y = Tensor::zeros({B, O, Ho, Wo}, DType::f64);
    for (int64_t n = 0; n < B; ++n)
        for (int64_t o = 0; o < O; ++o)
            for (int64_t h = 0; h < Ho; ++h)
                for (int64_t q = 0; q < Wo; ++q) {
                    double acc = b.defined() ? b.data<double>()[o] : 0;
                    for (int64_t c = 0; c < C; ++c)
                        for (int64_t i = 0; i < kh; ++i)
                            for (int64_t j = 0; j < kw; ++j) {
                                int64_t ih = h * s - p + i, iw = q * s - p + j;
                                if (ih < 0 || ih >= H || iw < 0 || iw >= W) continue;
                                acc += x.data<double>()[((n * C + c) * H + ih) * W + iw] *
                                       w.data<double>()[((o * C + c) * kh + i) * kw + j];
                            }
                    y.data<double>()[((n * O + o) * Ho + h) * Wo + q] = acc;
                }
    return y;
}

// Textbook transposed conv (f64): every input pixel scatters x * w[c, o] onto the output.
Tensor naive_conv_transpose(const Tensor& x, const Tensor& w, int s, int p) {
    const int64_t B = x.size(0), C = x.size(1), H = x.size(2), W = x.size(3), O = w.size(1), kh = w.size(2), kw = w.size(3);
    const int64_t Ho = (H - 1) * s - 2 * p + kh, Wo = (W - 1) * s - 2 * p + kw;
    Tensor y = Tensor::zeros({B, O, Ho, Wo}, DType::f64);
    for (int64_t n = 0; n < B; ++n)
        for (int64_t c = 0; c < C; ++c)
            for (int64_t h = 0; h < H; ++h)
                for (int64_t q = 0; q < W; ++q)
                    for (int64_t o = 0; o < O; ++o)
                        for (int64_t i = 0; i < kh; ++i)
                            for (int64_t j = 0; j < kw; ++j) {
                                int64_t oh = h * s - p + i, ow = q * s - p + j;
                                if (oh < 0 || oh >= Ho || ow < 0 || ow >= Wo) continue;
                                y.data<double>()[((n * O + o) * Ho + oh) * Wo + ow] +=
                                    x.data<double>()[((n * C + c) * H + h) * W + q] *
                                    w.data<double>()[((c * O + o) * kh + i) * kw + j];
                            }
    return y;
}
}  // namespace

TEST(Conv2d, ReferenceMatchesTextbookLoops) {
    struct Case { Shape x, w; int s, p; };
    for (const Case& c : {Case{{2, 3, 7, 6}, {4, 3, 3, 3}, 1, 1}, Case{{1, 2, 9, 8}, {3, 2, 3, 2}, 2, 2},
                          Case{{1, 1, 5, 5}, {2, 1, 5, 5}, 3, 0}, Case{{1, 4, 4, 6}, {5, 4, 1, 1}, 1, 0}}) {
        Tensor x = randn(c.x, 1), w = randn(c.w, 2), b = randn({c.w[0]}, 3);
        EXPECT_TENSOR_NEAR(conv2d(x, w, b, c.s, c.p), naive_conv(x, w, b, c.s, c.p), 1e-12);
    }
    for (const Case& c : {Case{{2, 3, 3, 4}, {3, 2, 2, 2}, 2, 0}, Case{{1, 2, 4, 3}, {2, 3, 3, 3}, 2, 1},
                          Case{{1, 4, 5, 5}, {4, 4, 1, 1}, 1, 0}}) {
        Tensor x = randn(c.x, 4), w = randn(c.w, 5);
        EXPECT_TENSOR_NEAR(conv_transpose2d(x, w, Tensor(), c.s, c.p), naive_conv_transpose(x, w, c.s, c.p), 1e-12);
    }
    EXPECT_THROW(conv2d(randn({1, 3, 4, 4}, 1), randn({2, 4, 3, 3}, 2), Tensor()), Error);
    EXPECT_THROW(conv2d(randn({1, 3, 2, 2}, 1), randn({2, 3, 3, 3}, 2), Tensor()), Error);
    EXPECT_THROW(conv2d(randn({1, 3, 4, 4}, 1), randn({2, 3, 3, 3}, 2), randn({3}, 3)), Error);
}

TEST(Conv2d, Float32OpMatchesFloat64Reference) {
    // Through the dispatcher (oneDNN for f32 when built with it), forward and all gradients; 32
    // input channels take the blocked layout, whose forward copy of x the backward pass reuses.
    for (int s = 1; s <= 2; ++s) {
        const int64_t ci = s == 1 ? 5 : 32, co = s == 1 ? 6 : 16;
        Tensor x = randn({2, ci, 9, 7}, 1), w = randn({co, ci, 3, 3}, 2, DType::f64, 0.2), b = randn({co}, 3);
        Tensor xf = x.to(DType::f32).set_requires_grad(), wf = w.to(DType::f32).set_requires_grad();
        Tensor bf = b.to(DType::f32).set_requires_grad();
        x.set_requires_grad(), w.set_requires_grad(), b.set_requires_grad();
        Tensor probe = randn({2, co, s == 1 ? 9 : 5, s == 1 ? 7 : 4}, 4);
        sum(mul(conv2d(x, w, b, s, 1), probe)).backward();
        Tensor yf = conv2d(xf, wf, bf, s, 1);
        sum(mul(yf, probe.to(DType::f32))).backward();
        EXPECT_TENSOR_NEAR(yf, conv2d(x.detach(), w.detach(), b.detach(), s, 1), 1e-4);
        EXPECT_TENSOR_NEAR(xf.grad(), x.grad(), 1e-4);
        EXPECT_TENSOR_NEAR(wf.grad(), w.grad(), 1e-3);
        EXPECT_TENSOR_NEAR(bf.grad(), b.grad(), 1e-3);
    }
}

#ifdef LSF_WITH_ONEDNN
TEST(Conv2dOnednn, MatchesReferenceKernels) {
    using kernels::Conv2dShape;
    const Conv2dShape shapes[] = {
        kernels::conv2d_shape(2, 5, 9, 7, 6, 3, 3, 1, 1),     // small odd channels
        kernels::conv2d_shape(1, 16, 12, 11, 32, 3, 3, 2, 1), // stride 2, odd width
        kernels::conv2d_shape(1, 20, 8, 8, 17, 1, 1, 1, 0),   // 1x1, 17 outputs
        kernels::conv2d_shape(2, 3, 7, 6, 4, 2, 2, 2, 0),     // k2 s2 on an odd height (short right pad)
        kernels::conv2d_shape(1, 32, 10, 9, 32, 3, 3, 1, 1),  // blocked layout on both sides
    };
    for (const Conv2dShape& s : shapes) {
        Tensor x = randn({s.B, s.Ci, s.H, s.W}, 1, DType::f32), w = randn({s.Co, s.Ci, s.kh, s.kw}, 2, DType::f32);
        Tensor b = randn({s.Co}, 3, DType::f32), dy = randn({s.B, s.Co, s.Ho, s.Wo}, 4, DType::f32);
        Tensor y1 = Tensor::empty(dy.shape()), y2 = Tensor::empty(dy.shape());
        kernels::conv2d_fwd_ref(s, x.data<float>(), w.data<float>(), b.data<float>(), y1.data<float>());
        ASSERT_TRUE(kernels::conv2d_fwd_onednn(s, x.data<float>(), w.data<float>(), b.data<float>(), y2.data<float>()));
        EXPECT_TENSOR_NEAR(y1, y2, 1e-4) << "forward Ci=" << s.Ci << " H=" << s.H;
        Tensor dx1 = Tensor::empty(x.shape()), dx2 = Tensor::empty(x.shape());
        Tensor dw1 = Tensor::empty(w.shape()), dw2 = Tensor::empty(w.shape());
        Tensor db1 = Tensor::empty({s.Co}), db2 = Tensor::empty({s.Co});
        kernels::conv2d_bwd_data_ref(s, dy.data<float>(), w.data<float>(), dx1.data<float>());
        kernels::conv2d_bwd_weights_ref(s, x.data<float>(), dy.data<float>(), dw1.data<float>(), db1.data<float>());
        ASSERT_TRUE(kernels::conv2d_bwd_onednn(s, x.data<float>(), w.data<float>(), dy.data<float>(), dx2.data<float>(),
                                               dw2.data<float>(), db2.data<float>()));
        EXPECT_TENSOR_NEAR(dx1, dx2, 1e-4) << "backward data Ci=" << s.Ci;
        EXPECT_TENSOR_NEAR(dw1, dw2, 1e-3) << "backward weights Ci=" << s.Ci;
        EXPECT_TENSOR_NEAR(db1, db2, 1e-3) << "backward bias Ci=" << s.Ci;
        // The separate entry points agree with the fused backward.
        Tensor dx3 = Tensor::empty(x.shape()), dw3 = Tensor::empty(w.shape());
        ASSERT_TRUE(kernels::conv2d_bwd_data_onednn(s, dy.data<float>(), w.data<float>(), dx3.data<float>()));
        ASSERT_TRUE(kernels::conv2d_bwd_weights_onednn(s, x.data<float>(), dy.data<float>(), dw3.data<float>(), nullptr));
        EXPECT_TENSOR_NEAR(dx3, dx2, 1e-5);
        EXPECT_TENSOR_NEAR(dw3, dw2, 1e-4);
    }
}

TEST(Conv2dOnednn, PrimitivesAreCachedByShape) {
    Tensor x = randn({1, 8, 6, 6}, 1, DType::f32), w = randn({8, 8, 3, 3}, 2, DType::f32);
    conv2d(x, w, Tensor(), 1, 1);
    const int n = kernels::conv2d_onednn_cache_size();
    for (int i = 0; i < 3; ++i) conv2d(x, w, Tensor(), 1, 1);
    EXPECT_EQ(kernels::conv2d_onednn_cache_size(), n);
    conv2d(randn({1, 8, 7, 6}, 3, DType::f32), w, Tensor(), 1, 1);
    EXPECT_EQ(kernels::conv2d_onednn_cache_size(), n + 1);
}
#endif
