// The bf16 mixed-precision training chain (lib/kernels/conv_bn_relu_train_onednn.h with bf16 = true,
// nn/fused/train_chain.h with Precision::bf16) against (a) its own arithmetic emulated in double with
// plain loops (bf16 rounding of the conv inputs, the weights and the BN gradient at the same places,
// everything else exact), (b) the f32 chain (a bf16-sized tolerance), (c) the f32 chain on
// bf16-rounded inputs and weights (exact in theory for a one-layer forward and its BN gradients);
// bit-identical repeats; the fallback to the f32 chain when oneDNN has no native bf16 kernel; the
// error on CPUs without AVX512_BF16.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "../test_util.h"
#include "lib/core/cpu_features.h"
#include "lib/kernels/bf16.h"
#include "lib/kernels/conv_bn_relu_train_onednn.h"
#include "nn/fused/fused_sequential.h"
#include "nn/layers.h"

#ifdef LSF_WITH_ONEDNN
#include <dnnl.hpp>
#include <omp.h>
#endif

using namespace lsf;

#ifdef LSF_WITH_ONEDNN
namespace {

using kernels::ConvBnLayer;

double rb(double v) { return kernels::bf16_to_f32(kernels::f32_to_bf16_ref(float(v))); }

std::vector<float> randv(int64_t n, uint64_t seed, double scale, double base = 0.0, bool round = false) {
    const Tensor t = test::randn({n}, seed, DType::f64, scale);
    std::vector<float> v(static_cast<size_t>(n));
    for (int64_t i = 0; i < n; ++i) v[size_t(i)] = float(base + t.data<double>()[i]);
    if (round)
        for (float& f : v) f = float(rb(f));
    return v;
}

// One chain's inputs: x (B, C, H, W), per layer w, gamma, beta, and the output gradient dy.
struct Case {
    int64_t B = 2, C = 0, H = 0, W = 0;
    std::vector<ConvBnLayer> layers;
    std::vector<std::vector<float>> w, gamma, beta;
    std::vector<float> x, dy;
    int64_t Ho = 0, Wo = 0;
    // specs: (co, stride) per layer, k 3, pad 1.
    Case(int64_t c, int64_t h, int64_t wd, const std::vector<std::pair<int64_t, int>>& specs, bool round, uint64_t seed)
        : C(c), H(h), W(wd) {
        x = randv(B * C * H * W, seed, 1.0, 0.0, round);
        int64_t ci = C, hh = H, ww = W;
        for (const auto& [co, st] : specs) {
            ConvBnLayer l;
            l.ci = ci, l.co = co, l.k = 3, l.stride = st, l.pad = 1, l.eps = 1e-3;
            w.push_back(randv(co * ci * 9, seed + 10 + w.size(), 1.0 / std::sqrt(double(ci * 9)), 0.0, round));
            gamma.push_back(randv(co, seed + 20 + gamma.size(), 0.3, 1.0));
            beta.push_back(randv(co, seed + 30 + beta.size(), 0.3));
            layers.push_back(l);
            ci = co, hh = (hh + 2 - 3) / st + 1, ww = (ww + 2 - 3) / st + 1;
        }
        Ho = hh, Wo = ww;
        dy = randv(B * ci * Ho * Wo, seed + 40, 1.0);
        for (size_t i = 0; i < layers.size(); ++i)
            layers[i].w = w[i].data(), layers[i].gamma = gamma[i].data(), layers[i].beta = beta[i].data();
    }
};

struct Result {
    std::vector<float> y, dx;
    std::vector<std::vector<float>> dw, dgamma, dbeta;
};

// emulate()'s results and, per value, the sum of the absolute values of its terms (the scale its
// rounding errors are proportional to: a gradient that is a cancelling sum is small next to it).
struct Emulated {
    Result r, terms;
    std::vector<std::vector<double>> out;  // per layer, the BN + ReLU output (its ReLU mask)
};

// The kernel, forward and backward; false when it declined.
bool run_kernel(const Case& c, bool bf16, Result* r) {
    kernels::ConvBnChainForward f;
    if (!kernels::conv_bn_relu_chain_forward_train(c.B, c.C, c.H, c.W, c.x.data(), c.layers, &f, bf16)) return false;
    EXPECT_EQ(f.Ho, c.Ho);
    const float* y = reinterpret_cast<const float*>(f.y.get());
    r->y.assign(y, y + c.dy.size());
    r->dx.assign(c.x.size(), 0.f);
    std::vector<float*> dw, dg, db;
    r->dw.clear(), r->dgamma.clear(), r->dbeta.clear();
    for (size_t l = 0; l < c.layers.size(); ++l) {
        r->dw.emplace_back(c.w[l].size()), r->dgamma.emplace_back(c.gamma[l].size());
        r->dbeta.emplace_back(c.beta[l].size());
    }
    for (size_t l = 0; l < c.layers.size(); ++l)
        dw.push_back(r->dw[l].data()), dg.push_back(r->dgamma[l].data()), db.push_back(r->dbeta[l].data());
    kernels::conv_bn_relu_chain_backward_train(*f.saved, c.layers, c.dy.data(), r->dx.data(), dw, dg, db);
    return true;
}

// Plain-loop 3x3 convolution pieces in double, NCHW, pad 1.
struct Conv {
    int64_t B, ci, co, h, w, st, ho, wo;
    template <class F> void each(F f) const {  // f(out index, in index, weight index)
        for (int64_t b = 0; b < B; ++b)
            for (int64_t o = 0; o < co; ++o)
                for (int64_t y = 0; y < ho; ++y)
                    for (int64_t x = 0; x < wo; ++x)
                        for (int64_t i = 0; i < ci; ++i)
                            for (int64_t ky = 0; ky < 3; ++ky)
                                for (int64_t kx = 0; kx < 3; ++kx) {
                                    const int64_t iy = y * st - 1 + ky, ix = x * st - 1 + kx;
                                    if (iy < 0 || iy >= h || ix < 0 || ix >= w) continue;
                                    f(((b * co + o) * ho + y) * wo + x, ((b * ci + i) * h + iy) * w + ix,
                                      ((o * ci + i) * 3 + ky) * 3 + kx);
                                }
    }
};

// The bf16 chain's arithmetic in double: q() rounds where the kernel stores bf16 (identity = the
// f32 chain's arithmetic). BN + ReLU as lib/kernels/bn_blocked.h (f32 scale / shift, the output and
// the BN gradient stored as f32).
// masks: take the ReLU masks of the backward from that emulation instead (to separate mask flips
// from rounding).
Emulated emulate(const Case& c, bool bf16, const Emulated* masks = nullptr) {
    auto q = [bf16](double v) { return bf16 ? rb(v) : double(float(v)); };
    const size_t n = c.layers.size();
    std::vector<std::vector<double>> in(n), conv(n), out(n), mean(n), invstd(n);
    std::vector<Conv> geo;
    std::vector<double> a(c.x.begin(), c.x.end());
    int64_t h = c.H, w = c.W;
    for (size_t l = 0; l < n; ++l) {
        const ConvBnLayer& L = c.layers[l];
        const int64_t ho = (h + 2 - 3) / L.stride + 1, wo = (w + 2 - 3) / L.stride + 1, HW = ho * wo;
        geo.push_back({c.B, L.ci, L.co, h, w, L.stride, ho, wo});
        for (double& v : a) v = q(v);
        in[l] = a;
        std::vector<double> z(size_t(c.B * L.co * HW), 0.0);
        geo[l].each([&](int64_t o, int64_t i, int64_t k) { z[size_t(o)] += a[size_t(i)] * q(c.w[l][size_t(k)]); });
        for (double& v : z) v = double(float(v));
        mean[l].assign(size_t(L.co), 0.0), invstd[l].assign(size_t(L.co), 0.0);
        std::vector<double> y(z.size());
        for (int64_t ch = 0; ch < L.co; ++ch) {
            double s = 0, s2 = 0;
            for (int64_t b = 0; b < c.B; ++b)
                for (int64_t p = 0; p < HW; ++p) s += z[size_t((b * L.co + ch) * HW + p)];
            const double m = s / double(c.B * HW);
            for (int64_t b = 0; b < c.B; ++b)
                for (int64_t p = 0; p < HW; ++p) s2 += std::pow(z[size_t((b * L.co + ch) * HW + p)] - m, 2);
            const double is = 1.0 / std::sqrt(s2 / double(c.B * HW) + L.eps), sc = double(c.gamma[l][size_t(ch)]) * is;
            const float scale = float(sc), shift = float(double(c.beta[l][size_t(ch)]) - m * sc);
            mean[l][size_t(ch)] = m, invstd[l][size_t(ch)] = is;
            for (int64_t b = 0; b < c.B; ++b)
                for (int64_t p = 0; p < HW; ++p) {
                    const size_t i = size_t((b * L.co + ch) * HW + p);
                    y[i] = std::max(double(float(z[i] * scale + shift)), 0.0);
                }
        }
        conv[l] = z, out[l] = y, a = y, h = ho, w = wo;
    }
    Emulated e;
    e.out = out;
    if (masks) out = masks->out;
    Result &r = e.r, &t = e.terms;
    r.y.assign(a.begin(), a.end()), t.y = r.y;
    r.dw.resize(n), r.dgamma.resize(n), r.dbeta.resize(n), t.dw.resize(n), t.dgamma.resize(n), t.dbeta.resize(n);
    std::vector<double> g(c.dy.begin(), c.dy.end());
    for (size_t l = n; l-- > 0;) {
        const ConvBnLayer& L = c.layers[l];
        const Conv& G = geo[l];
        const int64_t HW = G.ho * G.wo;
        const double M = double(c.B * HW);
        std::vector<double> dz(g.size());
        r.dgamma[l].resize(size_t(L.co)), r.dbeta[l].resize(size_t(L.co));
        t.dgamma[l].resize(size_t(L.co)), t.dbeta[l].resize(size_t(L.co));
        for (int64_t ch = 0; ch < L.co; ++ch) {
            double sg = 0, sgx = 0, ag = 0, agx = 0;
            const double m = mean[l][size_t(ch)], is = invstd[l][size_t(ch)];
            for (int64_t b = 0; b < c.B; ++b)
                for (int64_t p = 0; p < HW; ++p) {
                    const size_t i = size_t((b * L.co + ch) * HW + p);
                    const double gm = out[l][i] > 0 ? g[i] : 0.0;
                    sg += gm, sgx += gm * (conv[l][i] - m);
                    ag += std::fabs(gm), agx += std::fabs(gm * (conv[l][i] - m));
                }
            sgx *= is;
            t.dgamma[l][size_t(ch)] = float(agx * is), t.dbeta[l][size_t(ch)] = float(ag);
            r.dgamma[l][size_t(ch)] = float(sgx), r.dbeta[l][size_t(ch)] = float(sg);
            const double k = double(c.gamma[l][size_t(ch)]) * is, kb = -k * is * sgx / M;
            for (int64_t b = 0; b < c.B; ++b)
                for (int64_t p = 0; p < HW; ++p) {
                    const size_t i = size_t((b * L.co + ch) * HW + p);
                    const double gm = out[l][i] > 0 ? g[i] : 0.0;
                    dz[i] = q(double(float(k * gm + kb * conv[l][i] + (-k * sg / M - kb * m))));
                }
        }
        std::vector<double> dw(c.w[l].size(), 0.0), dx(in[l].size(), 0.0), aw(dw.size(), 0.0), ax(dx.size(), 0.0);
        G.each([&](int64_t o, int64_t i, int64_t k) {
            dw[size_t(k)] += in[l][size_t(i)] * dz[size_t(o)];
            dx[size_t(i)] += dz[size_t(o)] * q(c.w[l][size_t(k)]);
            aw[size_t(k)] += std::fabs(in[l][size_t(i)] * dz[size_t(o)]);
            ax[size_t(i)] += std::fabs(dz[size_t(o)] * q(c.w[l][size_t(k)]));
        });
        r.dw[l].assign(dw.begin(), dw.end()), t.dw[l].assign(aw.begin(), aw.end());
        if (l == 0) t.dx.assign(ax.begin(), ax.end());
        for (double& v : dx) v = double(float(v));
        g = dx;
    }
    r.dx.assign(g.begin(), g.end());
    return e;
}

double max_abs(const std::vector<float>& v) {
    double m = 0;
    for (float f : v) m = std::max(m, double(std::fabs(f)));
    return m;
}
// max |got - want| / max scale (scale = want when not given).
double rel_err(const std::vector<float>& got, const std::vector<float>& want, const std::vector<float>* scale = nullptr) {
    EXPECT_EQ(got.size(), want.size());
    double e = 0;
    for (size_t i = 0; i < got.size() && i < want.size(); ++i) e = std::max(e, std::fabs(double(got[i]) - want[i]));
    const double s = max_abs(scale ? *scale : want);
    return s > 0 ? e / s : e;
}

// ||got - want|| / ||want|| (Euclidean norms over the whole tensor).
double rel_l2(const std::vector<float>& got, const std::vector<float>& want) {
    double e = 0, n = 0;
    for (size_t i = 0; i < got.size() && i < want.size(); ++i)
        e += std::pow(double(got[i]) - want[i], 2), n += std::pow(double(want[i]), 2);
    return n > 0 ? std::sqrt(e / n) : std::sqrt(e);
}

// The worst relative error of every output and gradient (max |got - want| over the largest sum of
// absolute terms, `terms`), each checked against `tol`; printed per tensor when `print`.
double compare(const Result& got, const Result& want, const Result* terms, double tol, const std::string& what,
               bool print = false) {
    double worst = 0;
    std::string line = "  " + what + ":";
    auto one = [&](const std::vector<float>& g, const std::vector<float>& w, const std::vector<float>& t,
                   const std::string& name) {
        const double e = terms ? rel_err(g, w, &t) : rel_l2(g, w);
        EXPECT_LE(e, tol) << what << ": " << name;
        worst = std::max(worst, e);
        char buf[64];
        std::snprintf(buf, sizeof buf, " %s %.1e", name.c_str(), e);
        line += buf;
    };
    const Result& t = terms ? *terms : want;
    one(got.y, want.y, t.y, "y");
    one(got.dx, want.dx, t.dx, "dx");
    for (size_t l = 0; l < got.dw.size(); ++l) {
        const std::string s = std::to_string(l);
        one(got.dw[l], want.dw[l], t.dw[l], "dw" + s), one(got.dgamma[l], want.dgamma[l], t.dgamma[l], "dg" + s);
        one(got.dbeta[l], want.dbeta[l], t.dbeta[l], "db" + s);
    }
    if (print) std::printf("%s\n", line.c_str());
    return worst;
}

bool bit_equal(const Result& a, const Result& b) {
    bool eq = a.y == b.y && a.dx == b.dx;
    for (size_t l = 0; l < a.dw.size(); ++l)
        eq = eq && a.dw[l] == b.dw[l] && a.dgamma[l] == b.dgamma[l] && a.dbeta[l] == b.dbeta[l];
    return eq;
}

// Three layers (stride 1, 2, 1), 20 input channels (layer 0 reads oneDNN's pick of layout) or 32.
Case chain_case(int64_t cin, uint64_t seed) { return Case(cin, 24, 26, {{32, 1}, {32, 2}, {48, 1}}, false, seed); }

}  // namespace
#endif

// Tolerances (measured values printed). Kernel vs its emulation, per value max |diff| over the
// largest sum of absolute terms: the two round the same values to bf16 except where oneDNN's f32
// accumulation order vs double moves a value across a bf16 rounding boundary (one bf16 step for
// that element); measured <= 3e-4 (the input gradient, largest), bound 2e-3, while a wrong term
// or a missing rounding is O(1e-2 .. 1). Kernel vs the f32 chain, Euclidean relative error over
// each tensor: the forward differs by bf16 rounding (2^-9 relative per rounded value; measured
// 5e-3, bound 0.25 like the rest), but every gradient also carries the ReLU mask flips of
// pre-activations within that difference of 0: each flip changes one masked gradient value by its
// full size, so the relative error grows as the square root of the flipped fraction (measured
// 5e-2 .. 1.2e-1 on these random-gradient maps; a training gradient is not a random sum, and the
// AP check of docs/performance.md is the end-to-end test). The same bf16 arithmetic with the f32
// masks (emulated) is within 6e-3 of f32 (bound 2e-2): the flips, not the rounding, are the
// difference.
TEST(FusedBf16Train, ChainEqualsEmulatedBf16AndF32WithinTolerance) {
#ifndef LSF_WITH_ONEDNN
    GTEST_SKIP() << "built without oneDNN: there is no bf16 training chain";
#else
    if (!cpu_has_avx512_bf16()) GTEST_SKIP() << "no AVX512_BF16 on this CPU: the bf16 training chain cannot run";
    for (const int64_t cin : {32, 20}) {
        SCOPED_TRACE("input channels " + std::to_string(cin));
        const Case c = chain_case(cin, 100 + uint64_t(cin));
        Result bf, f32;
        ASSERT_TRUE(run_kernel(c, true, &bf)) << "the bf16 chain declined a plain 3x3 stack";
        ASSERT_TRUE(run_kernel(c, false, &f32));
        const Emulated emu_bf = emulate(c, true), emu_f32 = emulate(c, false);
        const double e_emu = compare(bf, emu_bf.r, &emu_bf.terms, 2e-3, "bf16 chain vs emulated bf16", true);
        const double e_f32 = compare(bf, f32, nullptr, 0.25, "bf16 chain vs f32 chain (L2)", true);
        const double e_ref = compare(f32, emu_f32.r, &emu_f32.terms, 1e-4, "f32 chain vs emulated f32");
        // The same bf16 arithmetic with the f32 chain's ReLU masks: what remains is rounding.
        const Emulated emu_masked = emulate(c, true, &emu_f32);
        const double e_mask = compare(emu_masked.r, emu_f32.r, nullptr, 2e-2, "emulated bf16, f32 masks, vs f32 (L2)", true);
        std::printf("[bf16 train, %lld channels] worst rel. error vs emulated bf16 %.2e, vs f32 chain %.2e (L2), "
                    "the same with the f32 masks %.2e (L2); f32 chain vs emulated f32 %.2e\n",
                    (long long)cin, e_emu, e_f32, e_mask, e_ref);
        EXPECT_GT(e_f32, 100 * e_emu) << "the bf16 chain looks like the f32 chain";
    }
#endif
}

// One layer on inputs and weights that are bf16 values already: the bf16 conv then multiplies the
// same numbers as the f32 conv and adds the exact products in f32 (only the order differs), so the
// forward and the BN gradients (functions of the conv output and dy alone) agree to f32 rounding
// (bound 1e-5 relative; the conv gradients differ: the BN gradient is rounded to bf16 before them).
TEST(FusedBf16Train, OneLayerOnBf16ValuesEqualsF32Chain) {
#ifndef LSF_WITH_ONEDNN
    GTEST_SKIP() << "built without oneDNN: there is no bf16 training chain";
#else
    if (!cpu_has_avx512_bf16()) GTEST_SKIP() << "no AVX512_BF16 on this CPU: the bf16 training chain cannot run";
    const Case c(32, 12, 14, {{48, 1}}, true, 7);
    Result bf, f32;
    ASSERT_TRUE(run_kernel(c, true, &bf));
    ASSERT_TRUE(run_kernel(c, false, &f32));
    const double ey = rel_err(bf.y, f32.y), eg = rel_err(bf.dgamma[0], f32.dgamma[0]),
                 eb = rel_err(bf.dbeta[0], f32.dbeta[0]), ew = rel_err(bf.dw[0], f32.dw[0]);
    std::printf("[bf16 train, one layer on bf16 values] rel. error y %.2e dgamma %.2e dbeta %.2e (dw %.2e)\n", ey, eg,
                eb, ew);
    EXPECT_LE(ey, 1e-5);
    EXPECT_LE(eg, 1e-5);
    EXPECT_LE(eb, 1e-5);
    EXPECT_GT(ew, 1e-5) << "the BN gradient should be rounded to bf16 before the weight gradient";
#endif
}

// Two runs are bit-identical; 1 vs 2 threads reported (oneDNN's bf16 backward-weights kernel splits
// its reduction by the thread count; see the printed line).
TEST(FusedBf16Train, RepeatsAreBitIdentical) {
#ifndef LSF_WITH_ONEDNN
    GTEST_SKIP() << "built without oneDNN: there is no bf16 training chain";
#else
    if (!cpu_has_avx512_bf16()) GTEST_SKIP() << "no AVX512_BF16 on this CPU: the bf16 training chain cannot run";
    const Case c = chain_case(20, 55);
    Result a, b, one;
    ASSERT_TRUE(run_kernel(c, true, &a));
    ASSERT_TRUE(run_kernel(c, true, &b));
    EXPECT_TRUE(bit_equal(a, b));
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
    ASSERT_TRUE(run_kernel(c, true, &one));
    omp_set_num_threads(threads);
    std::printf("[bf16 train] 1 vs %d threads: %s\n", threads, bit_equal(a, one) ? "bit-identical" : "differ");
#endif
}

// A BaseBEVBackbone-shaped block "TestBlock" in training mode: ZeroPad2d(1) Conv2d(32, 32, 3, pad 0)
// BN ReLU, then `more` layers Conv2d(32, 32, 3, pad 1) BN ReLU; weights from Rng(3).
static std::unique_ptr<nn::FusedSequential> test_block(int more) {
    Rng rng(3);
    auto seq = std::make_unique<nn::FusedSequential>("TestBlock");
    seq->add(std::make_shared<nn::ZeroPad2d>(1));
    for (int l = 0; l <= more; ++l) {
        seq->add(std::make_shared<nn::Conv2d>(32, 32, 3, 1, l == 0 ? 0 : 1, false, rng));
        seq->add(std::make_shared<nn::BatchNorm2d>(32));
        seq->add(std::make_shared<nn::ReLU>());
    }
    seq->train();
    return seq;
}

// A CPU where oneDNN has no native bf16 kernel (oneDNN capped at plain AVX-512, which has only its
// bf16 emulation): the kernel declines the bf16 plan, and FusedSequential runs the f32 chain instead,
// bit for bit, counted as a bf16 fallback. In a fresh process (the ISA cap must precede any oneDNN use).
TEST(FusedBf16Train, NoNativeBf16KernelFallsBackToTheF32Chain) {
#ifndef LSF_WITH_ONEDNN
    GTEST_SKIP() << "built without oneDNN: there is no bf16 training chain";
#else
    GTEST_FLAG_SET(death_test_style, "threadsafe");
    EXPECT_EXIT(
        {
            if (dnnl::set_max_cpu_isa(dnnl::cpu_isa::avx512_core) != dnnl::status::success) std::exit(3);
            const Case c = chain_case(32, 9);
            Result r;
            if (run_kernel(c, true, &r)) std::exit(4);  // the bf16 plan must be declined
            const std::unique_ptr<nn::FusedSequential> block = test_block(0);
            nn::FusedSequential& seq = *block;
            const Tensor x = test::randn({2, 32, 10, 12}, 4, DType::f32);
            const Tensor y32 = seq.forward(x);
            seq.set_train_precision(nn::Precision::bf16);
            const nn::FusedPathStats s0 = nn::fused_path_stats();
            const Tensor yb = seq.forward(x);
            const nn::FusedPathStats s1 = nn::fused_path_stats();
            if (s1.bf16_fallback - s0.bf16_fallback != 1 || s1.fused_training_bf16 != s0.fused_training_bf16 ||
                s1.fused_training - s0.fused_training != 1)
                std::exit(5);
            std::exit(test::max_abs_diff(y32, yb) == 0.0 ? 0 : 6);
        },
        ::testing::ExitedWithCode(0), "TestBlock: bf16 training chain not used: oneDNN has no native bf16 primitive");
#endif
}

// The module path: FusedSequential with Precision::bf16 runs the bf16 chain (counted), its result
// differs from f32 by bf16 rounding only, and f32 afterwards is bit for bit the f32 chain again.
TEST(FusedBf16Train, FusedSequentialSwitch) {
#ifndef LSF_WITH_ONEDNN
    GTEST_SKIP() << "built without oneDNN: there is no bf16 training chain";
#else
    if (!cpu_has_avx512_bf16()) GTEST_SKIP() << "no AVX512_BF16 on this CPU: the bf16 training chain cannot run";
    const std::unique_ptr<nn::FusedSequential> block = test_block(1);
    nn::FusedSequential& seq = *block;
    const Tensor x = test::randn({2, 32, 10, 12}, 4, DType::f32);
    const Tensor y32 = seq.forward(x);
    seq.set_train_precision(nn::Precision::bf16);
    const nn::FusedPathStats s0 = nn::fused_path_stats();
    const Tensor yb = seq.forward(x);
    const nn::FusedPathStats s1 = nn::fused_path_stats();
    EXPECT_EQ(s1.fused_training_bf16 - s0.fused_training_bf16, 1);
    EXPECT_EQ(s1.bf16_fallback - s0.bf16_fallback, 0);
    const double e = test::max_abs_diff(yb, y32), scale = test::max_abs(y32);
    EXPECT_GT(e, 0.0);
    EXPECT_LE(e, 5e-2 * scale);
    seq.set_train_precision(nn::Precision::f32);
    EXPECT_EQ(test::max_abs_diff(seq.forward(x), y32), 0.0);
#endif
}

// Without AVX512_BF16 (forced off here) asking for bf16 training is an error naming the feature.
TEST(FusedBf16Train, WithoutTheCpuFeatureIsAnError) {
    setenv("LSF_FORCE_NO_BF16", "1", 1);
    try {
        require_avx512_bf16("bf16 training");
        ADD_FAILURE() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("AVX512_BF16"), std::string::npos) << e.what();
    }
    unsetenv("LSF_FORCE_NO_BF16");
}
