// conv2d / conv_transpose2d: float64 gradient checks (reference kernels and the kernel == stride
// GEMM path), the reference against textbook loops written here, the GEMM path of conv_transpose2d
// against textbook loops (forward and all gradients, f64 and f32; thread-count independent), and
// the oneDNN kernels against the reference (forward, backward data, backward weights + bias) over
// strides, paddings, odd sizes and channels not a multiple of 16.
#ifdef _OPENMP
#include <omp.h>
#endif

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
    // Kernel == stride, no padding (the first case too): the GEMM path.
    gradcheck("conv_transpose2d", [](const V& v) { return conv_transpose2d(v[0], v[1], v[2], 1, 0); },
              {randn({2, 3, 3, 2}, 6), randn({3, 4, 1, 1}, 7), randn({4}, 8)});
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

// Every tap of a transposed conv of x (B, C, H, W) with w (C, O, kh, kw) onto a (B, O, Ho, Wo)
// output: f(x index, w index, output index) for each input pixel, output channel and kernel offset
// that lands inside the output.
template <class F>
void for_each_deconv_tap(const Tensor& x, const Tensor& w, int s, int p, int64_t Ho, int64_t Wo, F f) {
    const int64_t B = x.size(0), C = x.size(1), H = x.size(2), W = x.size(3), O = w.size(1), kh = w.size(2), kw = w.size(3);
    for (int64_t n = 0; n < B; ++n)
        for (int64_t c = 0; c < C; ++c)
            for (int64_t h = 0; h < H; ++h)
                for (int64_t q = 0; q < W; ++q)
                    for (int64_t o = 0; o < O; ++o)
                        for (int64_t i = 0; i < kh; ++i)
                            for (int64_t j = 0; j < kw; ++j) {
                                const int64_t oh = h * s - p + i, ow = q * s - p + j;
                                if (oh < 0 || oh >= Ho || ow < 0 || ow >= Wo) continue;
                                f(((n * C + c) * H + h) * W + q, ((c * O + o) * kh + i) * kw + j,
                                  ((n * O + o) * Ho + oh) * Wo + ow);
                            }
}

// Textbook transposed conv (f64): every input pixel scatters x * w[c, o] onto the output.
Tensor naive_conv_transpose(const Tensor& x, const Tensor& w, int s, int p) {
    const int64_t Ho = (x.size(2) - 1) * s - 2 * p + w.size(2), Wo = (x.size(3) - 1) * s - 2 * p + w.size(3);
    Tensor y = Tensor::zeros({x.size(0), w.size(1), Ho, Wo}, DType::f64);
    const double *xd = x.data<double>(), *wd = w.data<double>();
    double* yd = y.data<double>();
    for_each_deconv_tap(x, w, s, p, Ho, Wo, [&](int64_t ix, int64_t iw, int64_t iy) { yd[iy] += xd[ix] * wd[iw]; });
    return y;
}

// Its gradients for dy (f64): dx[n,c,h,q] = sum dy[n,o,oh,ow] w[c,o,i,j], dw[c,o,i,j] = sum x[n,c,h,q] dy[n,o,oh,ow].
void naive_conv_transpose_grads(const Tensor& x, const Tensor& w, const Tensor& dy, int s, int p, Tensor& dx,
                                Tensor& dw) {
    dx = Tensor::zeros(x.shape(), DType::f64), dw = Tensor::zeros(w.shape(), DType::f64);
    const double *xd = x.data<double>(), *wd = w.data<double>(), *g = dy.data<double>();
    double *dxd = dx.data<double>(), *dwd = dw.data<double>();
    for_each_deconv_tap(x, w, s, p, dy.size(2), dy.size(3), [&](int64_t ix, int64_t iw, int64_t iy) {
        dxd[ix] += g[iy] * wd[iw];
        dwd[iw] += g[iy] * xd[ix];
    });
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
        backward(sum(mul(conv2d(x, w, b, s, 1), probe)));
        Tensor yf = conv2d(xf, wf, bf, s, 1);
        backward(sum(mul(yf, probe.to(DType::f32))));
        EXPECT_TENSOR_NEAR(yf, conv2d(x.detach(), w.detach(), b.detach(), s, 1), 1e-4);
        EXPECT_TENSOR_NEAR(xf.grad(), x.grad(), 1e-4);
        EXPECT_TENSOR_NEAR(wf.grad(), w.grad(), 1e-3);
        EXPECT_TENSOR_NEAR(bf.grad(), b.grad(), 1e-3);
    }
}

TEST(ConvTranspose2d, KernelEqualsStrideGemmMatchesTextbookLoops) {
    // k = s = 1, 2, 3 with no padding take the GEMM path (k = 1 writes the GEMM straight into y).
    // B = 2, odd H and W, channels not a multiple of 16, with and without bias, f64 and f32.
    struct Case { int64_t ci, co, h, w; };
    for (int k = 1; k <= 3; ++k)
        for (const Case& c : {Case{3, 4, 5, 7}, Case{20, 17, 3, 9}})
            for (bool bias : {false, true})
                for (DType dt : {DType::f64, DType::f32}) {
                    Tensor x = randn({2, c.ci, c.h, c.w}, 1), w = randn({c.ci, c.co, k, k}, 2), b = randn({c.co}, 3);
                    Tensor dy = randn({2, c.co, c.h * k, c.w * k}, 4), dx, dw;
                    naive_conv_transpose_grads(x, w, dy, k, 0, dx, dw);
                    Tensor xt = x.to(dt).set_requires_grad(), wt = w.to(dt).set_requires_grad();
                    Tensor bt = bias ? b.to(dt).set_requires_grad() : Tensor();
                    Tensor y = conv_transpose2d(xt, wt, bt, k, 0);
                    backward(y, dy.to(dt));
                    Tensor y_ref = naive_conv_transpose(x, w, k, 0);
                    if (bias) y_ref = add(y_ref, reshape(b, {1, c.co, 1, 1}));
                    const double tol = dt == DType::f64 ? 1e-12 : 1e-4;
                    const std::string what = "k=" + std::to_string(k) + " ci=" + std::to_string(c.ci) +
                                             (bias ? " bias " : " ") + dtype_name(dt);
                    EXPECT_TENSOR_NEAR(y, y_ref, tol) << what;
                    EXPECT_TENSOR_NEAR(xt.grad(), dx, tol) << what;
                    EXPECT_TENSOR_NEAR(wt.grad(), dw, 10 * tol) << what;
                    if (bias) {
                        EXPECT_TENSOR_NEAR(bt.grad(), sum(dy, {0, 2, 3}), 10 * tol) << what;
                    }
                }
}

#ifdef _OPENMP
TEST(ConvTranspose2d, KernelEqualsStrideGemmDoesNotDependOnThreadCount) {
    // Large enough for the GEMMs to split into tiles; output and gradients bit-identical on 1 thread.
    const auto [a, b] = lsf::test::on_default_and_one_thread([] {
        Tensor x = randn({2, 64, 40, 39}, 1, DType::f32).set_requires_grad();
        Tensor w = randn({64, 48, 2, 2}, 2, DType::f32).set_requires_grad();
        Tensor y = conv_transpose2d(x, w, Tensor(), 2, 0);
        backward(y, randn(y.shape(), 3, DType::f32));
        return std::vector<Tensor>{y, x.grad(), w.grad()};
    });
    EXPECT_EQ(a, b);
}
#endif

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

// A oneDNN primitive keeps the thread count it was created with, so the cache keys on it: after
// omp_set_num_threads(k) the same shape gets a primitive of its own (one made at 1 thread would
// run the 2-thread forward on one thread), and going back reuses the first.
TEST(Conv2dOnednn, PrimitivesAreCachedPerThreadCount) {
    const int saved = omp_get_max_threads();
    Tensor x = randn({1, 8, 9, 6}, 4, DType::f32), w = randn({8, 8, 3, 3}, 5, DType::f32);
    omp_set_num_threads(1);
    const Tensor y1 = conv2d(x, w, Tensor(), 1, 1);
    const int n = kernels::conv2d_onednn_cache_size();
    omp_set_num_threads(2);
    const Tensor y2 = conv2d(x, w, Tensor(), 1, 1);
    EXPECT_EQ(kernels::conv2d_onednn_cache_size(), n + 1) << "the 2-thread call reused the 1-thread primitive";
    omp_set_num_threads(1);
    conv2d(x, w, Tensor(), 1, 1);
    EXPECT_EQ(kernels::conv2d_onednn_cache_size(), n + 1);
    omp_set_num_threads(saved);
    EXPECT_TENSOR_NEAR(y1, y2, 1e-5);
}
#endif
