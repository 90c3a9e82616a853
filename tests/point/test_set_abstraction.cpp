// QueryAndGroup and StackSAModuleMSG: grouped values by hand (relative xyz, features, empty balls
// zeroed, use_xyz off), the SA forward against a plain-loop re-implementation in eval mode (an empty
// ball gives MLP(0), not 0, as upstream), and float64 central-difference gradients of grouping and
// of a two-scale, two-layer SA on a few centres (features and every MLP parameter).
#include <cmath>

#include "lib/point/set_abstraction.h"
#include "lib/core/rng.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::point;
using test::randn;

namespace {

Tensor cloud(const std::vector<float>& v) { return Tensor::from_vector<float>(v, {int64_t(v.size() / 3), 3}); }

Tensor points(int64_t n, uint64_t seed, double spread) {
    Rng rng(seed);
    std::vector<float> v;
    for (int64_t i = 0; i < 3 * n; ++i) v.push_back(float(rng.normal(0, spread)));
    return cloud(v);
}

SharedMlpLayer layer(int64_t cin, int64_t cout, uint64_t seed) {
    SharedMlpLayer l;
    l.weight = randn({cout, cin}, seed, DType::f64, 1.0 / std::sqrt(double(cin)));
    l.gamma = add_scalar(abs(randn({cout}, seed + 1)), 0.5);
    l.beta = randn({cout}, seed + 2, DType::f64, 0.3);
    l.running_mean = randn({cout}, seed + 3, DType::f64, 0.2);
    l.running_var = add_scalar(abs(randn({cout}, seed + 4)), 0.5);
    return l;
}

}  // namespace

TEST(QueryAndGroup, RelativeXyzFeaturesAndEmptyBallsZeroed) {
    Tensor xyz = cloud({0, 0, 0, 1, 0, 0, 0.2f, 0.1f, 0, 7, 7, 7});
    Tensor c = cloud({0.1f, 0, 0, 7, 7, 7, 30, 0, 0});  // frame 0: one centre; frame 1: a hit, an empty ball
    Tensor f = randn({4, 2}, 1);
    const std::vector<int64_t> xc = {3, 1}, cc = {1, 2};
    BallQueryResult q = ball_query(xyz, xc, c, cc, 0.5f, 3);
    Tensor g = query_and_group(xyz, xc, c, cc, f, q, true);  // (3, 3, 5)
    ASSERT_EQ(g.shape(), (Shape{3, 3, 5}));
    const double* pg = g.data<double>();
    const double* pf = f.data<double>();
    auto row = [&](int m, int s) { return pg + (m * 3 + s) * 5; };
    // centre 0: hits 0, 2 then padding with 0.
    EXPECT_EQ(row(0, 0)[0], double(0.f - 0.1f));
    EXPECT_EQ(row(0, 1)[0], double(0.2f - 0.1f));
    EXPECT_EQ(row(0, 1)[1], double(0.1f));
    EXPECT_EQ(row(0, 1)[3], pf[4]);
    EXPECT_EQ(row(0, 2)[4], pf[1]);
    // centre 1: point 3 (frame-local index 0) at zero offset; centre 2: all zero.
    EXPECT_EQ(row(1, 0)[0], 0.0);
    EXPECT_EQ(row(1, 2)[3], pf[6]);
    for (int s = 0; s < 3; ++s)
        for (int k = 0; k < 5; ++k) EXPECT_EQ(row(2, s)[k], 0.0);
    Tensor only = query_and_group(xyz, xc, c, cc, f, q, false);
    EXPECT_EQ(only.shape(), (Shape{3, 3, 2}));
    EXPECT_EQ(query_and_group(xyz, xc, c, cc, Tensor(), q, true).shape(), (Shape{3, 3, 3}));
}

TEST(QueryAndGroup, GradientInFeatures) {
    Tensor xyz = points(30, 2, 0.6);
    Tensor c = points(6, 3, 0.6);
    BallQueryResult q = ball_query(xyz, {20, 10}, c, {4, 2}, 0.7f, 5);
    test::gradcheck("query_and_group", [&](const std::vector<Tensor>& v) {
        return query_and_group(xyz, {20, 10}, c, {4, 2}, v[0], q, true);
    }, {randn({30, 4}, 4)});
}

TEST(StackSA, EvalForwardMatchesPlainLoops) {
    Tensor xyz = points(40, 5, 0.8);
    Tensor c = cloud({0, 0, 0, 0.3f, -0.2f, 0.1f, 50, 50, 50});  // the last is an empty ball
    Tensor f = randn({40, 2}, 6);
    std::vector<SAScale> scales = {{0.6f, 4, {layer(5, 3, 10), layer(3, 4, 20)}}};
    Tensor out = stack_sa_msg(xyz, {40}, c, {3}, f, scales, false);
    ASSERT_EQ(out.shape(), (Shape{3, 4}));
    BallQueryResult q = ball_query_reference(xyz, {40}, c, {3}, 0.6f, 4);
    for (int64_t m = 0; m < 3; ++m) {
        std::vector<double> best(4, -1e300);
        for (int64_t s = 0; s < 4; ++s) {
            std::vector<double> x(5, 0.0);
            if (!q.empty.data<uint8_t>()[m]) {
                const int64_t k = q.idx.data<int32_t>()[m * 4 + s];
                for (int a = 0; a < 3; ++a) x[size_t(a)] = double(xyz.data<float>()[k * 3 + a] - c.data<float>()[m * 3 + a]);
                for (int a = 0; a < 2; ++a) x[size_t(3 + a)] = f.data<double>()[k * 2 + a];
            }
            for (const SharedMlpLayer& l : scales[0].mlp) {
                const int64_t co = l.weight.size(0), ci = l.weight.size(1);
                std::vector<double> y(static_cast<size_t>(co));
                for (int64_t o = 0; o < co; ++o) {
                    double acc = 0;
                    for (int64_t i = 0; i < ci; ++i) acc += l.weight.data<double>()[o * ci + i] * x[size_t(i)];
                    const double bn = (acc - l.running_mean.data<double>()[o]) /
                                          std::sqrt(l.running_var.data<double>()[o] + 1e-5) * l.gamma.data<double>()[o] +
                                      l.beta.data<double>()[o];
                    y[size_t(o)] = std::max(0.0, bn);
                }
                x = y;
            }
            for (int o = 0; o < 4; ++o) best[size_t(o)] = std::max(best[size_t(o)], x[size_t(o)]);
        }
        for (int o = 0; o < 4; ++o) EXPECT_NEAR(out.data<double>()[m * 4 + o], best[size_t(o)], 1e-12) << m << " " << o;
    }
    EXPECT_EQ(q.empty.data<uint8_t>()[2], 1);
}

TEST(StackSA, TwoScaleGradientsOnAFewCentres) {
    Tensor xyz = points(50, 7, 0.7);
    Tensor c = points(5, 8, 0.5);
    const std::vector<int64_t> xc = {30, 20}, cc = {3, 2};
    // inputs: features, then per scale and layer: weight, gamma, beta.
    std::vector<Tensor> in = {randn({50, 3}, 9)};
    const std::vector<std::pair<int64_t, int64_t>> dims = {{6, 4}, {4, 3}, {6, 5}, {5, 2}};
    for (size_t i = 0; i < dims.size(); ++i) {
        SharedMlpLayer l = layer(dims[i].first, dims[i].second, 30 + 10 * i);
        in.push_back(l.weight);
        in.push_back(l.gamma);
        in.push_back(l.beta);
    }
    auto f = [&](const std::vector<Tensor>& v) {
        std::vector<SAScale> sc = {{0.6f, 4, {}}, {1.1f, 6, {}}};
        for (size_t i = 0; i < dims.size(); ++i) {
            SharedMlpLayer l;
            l.weight = v[1 + 3 * i];
            l.gamma = v[2 + 3 * i];
            l.beta = v[3 + 3 * i];
            l.running_mean = Tensor::zeros({dims[i].second}, DType::f64);
            l.running_var = Tensor::ones({dims[i].second}, DType::f64);
            sc[i / 2].mlp.push_back(l);
        }
        return stack_sa_msg(xyz, xc, c, cc, v[0], sc, true);
    };
    EXPECT_EQ(f(in).shape(), (Shape{5, 5}));
    test::gradcheck("stack_sa_msg", f, in, 1e-6, 1e-5);
}

// stack_sa_msg_fused (the first layer applied before grouping, centres chunked in eval mode) against
// stack_sa_msg: outputs, BatchNorm running statistics and gradients, in f64 (train and eval), and in
// f32 the chunked eval pass bit for bit equal to one pass.
TEST(StackSAFused, MatchesTheReferenceAndChunksAreBitIdentical) {
    Tensor xyz = points(90, 12, 0.8);
    Tensor c = points(23, 13, 0.6);
    c.data<float>()[0] = 40.f;  // an empty ball: MLP(0) in both
    const std::vector<int64_t> xc = {50, 40}, cc = {13, 10};
    const Tensor f = randn({90, 4}, 14);
    auto scales = [](DType dt) {
        std::vector<SAScale> s = {{0.7f, 5, {layer(7, 6, 50), layer(6, 4, 60)}}, {1.3f, 8, {layer(7, 3, 70)}}};
        for (auto& sc : s)
            for (auto& l : sc.mlp)
                for (Tensor* t : {&l.weight, &l.gamma, &l.beta, &l.running_mean, &l.running_var}) *t = t->to(dt);
        return s;
    };
    for (bool training : {true, false}) {
        std::vector<SAScale> a = scales(DType::f64), b = scales(DType::f64);
        Tensor fa = f.clone(), fb = f.clone();
        fa.set_requires_grad(true);
        fb.set_requires_grad(true);
        for (auto* s : {&a, &b})
            for (auto& sc : *s)
                for (auto& l : sc.mlp) l.weight.set_requires_grad(true);
        const Tensor ref = stack_sa_msg(xyz, xc, c, cc, fa, a, training);
        const Tensor got = stack_sa_msg_fused(xyz, xc, c, cc, fb, b, training, training ? 0 : 4);
        EXPECT_TENSOR_NEAR(got, ref, 1e-12);
        const Tensor probe = randn(ref.shape(), 15);
        backward(sum(ref * probe));
        backward(sum(got * probe));
        EXPECT_TENSOR_NEAR(fb.grad(), fa.grad(), 1e-12);
        for (size_t s = 0; s < a.size(); ++s)
            for (size_t l = 0; l < a[s].mlp.size(); ++l) {
                EXPECT_TENSOR_NEAR(b[s].mlp[l].weight.grad(), a[s].mlp[l].weight.grad(), 1e-12);
                EXPECT_TENSOR_NEAR(b[s].mlp[l].running_mean, a[s].mlp[l].running_mean, 1e-14);
                EXPECT_TENSOR_NEAR(b[s].mlp[l].running_var, a[s].mlp[l].running_var, 1e-14);
            }
    }
    NoGradGuard ng;
    std::vector<SAScale> s32 = scales(DType::f32);
    const Tensor f32 = f.to(DType::f32);
    const std::vector<float> whole = stack_sa_msg_fused(xyz, xc, c, cc, f32, s32, false, 0).to_vector<float>();
    for (int64_t chunk : {1, 5, 13, 22})
        EXPECT_EQ(stack_sa_msg_fused(xyz, xc, c, cc, f32, s32, false, chunk).to_vector<float>(), whole) << chunk;
    EXPECT_TENSOR_NEAR(stack_sa_msg_fused(xyz, xc, c, cc, f32, s32, false, 5), stack_sa_msg(xyz, xc, c, cc, f32, s32, false),
                       1e-5);
}
