// Gradient checks and value tests of softmax, log_softmax, dropout, batch_norm (+ fused ReLU) and
// the loss primitives (smooth_l1, sigmoid_focal_loss as OpenPCDet's loss_utils.py over integer and
// fractional gamma, BCE, CE).
#ifdef _OPENMP
#include <omp.h>
#endif

#include "tests/test_util.h"

using namespace lsf;
using test::gradcheck;
using test::randn;
using V = std::vector<Tensor>;

GRADCHECK_TEST(softmax) {
    gradcheck("softmax", [](const V& v) { return softmax(v[0], 1); }, {randn({2, 4, 3}, 1)});
    gradcheck("softmax", [](const V& v) { return softmax(v[0], -1); }, {randn({3, 5}, 2, DType::f64, 3.0)});
}

GRADCHECK_TEST(log_softmax) {
    gradcheck("log_softmax", [](const V& v) { return log_softmax(v[0], 1); }, {randn({2, 4, 3}, 3)});
    gradcheck("log_softmax", [](const V& v) { return log_softmax(v[0], 0); }, {randn({5, 2}, 4, DType::f64, 3.0)});
}

TEST(Softmax, ValuesAndStability) {
    Tensor x = Tensor::from_vector<float>({1000, 1001, 1002, 0, 0, 0}, {2, 3});
    std::vector<float> y = softmax(x, 1).to_vector<float>();
    const double e = std::exp(1.0), z = 1 + e + e * e;
    EXPECT_NEAR(y[0], 1 / z, 1e-6);
    EXPECT_NEAR(y[2], e * e / z, 1e-6);
    EXPECT_NEAR(y[4], 1.0 / 3, 1e-6);
    std::vector<float> ly = log_softmax(x, 1).to_vector<float>();
    EXPECT_NEAR(ly[1], 1 - std::log(z), 1e-5);
    EXPECT_NEAR(ly[3], -std::log(3.0), 1e-6);
}

GRADCHECK_TEST(dropout) {
    gradcheck("dropout", [](const V& v) { return dropout(v[0], 0.3, true, 42); }, {randn({50}, 1)});
}

TEST(Dropout, SeededThreadIndependentAndScaled) {
    Tensor x = Tensor::ones({100000});
    std::vector<float> a = dropout(x, 0.25, true, 7).to_vector<float>();
    int64_t kept = 0;
    for (float v : a) {
        ASSERT_TRUE(v == 0.f || std::abs(v - 1 / 0.75f) < 1e-6f);
        kept += v != 0.f;
    }
    EXPECT_NEAR(double(kept) / 100000, 0.75, 0.01);
    EXPECT_EQ(dropout(x, 0.25, true, 7).to_vector<float>(), a);
    EXPECT_NE(dropout(x, 0.25, true, 8).to_vector<float>(), a);
#ifdef _OPENMP
    const int n = omp_get_max_threads();
    omp_set_num_threads(1);
    EXPECT_EQ(dropout(x, 0.25, true, 7).to_vector<float>(), a);
    omp_set_num_threads(n);
#endif
    EXPECT_EQ(dropout(x, 0.25, false, 7).to_vector<float>(), x.to_vector<float>());
    EXPECT_THROW(dropout(x, 1.0, true, 7), Error);
}

namespace {
// gradcheck of batch_norm (or batch_norm_relu) on x, gamma, beta in one mode.
void check_bn(const Shape& shape, bool training, bool relu, uint64_t seed) {
    const int64_t C = shape[1];
    Tensor rm = randn({C}, seed + 10), rv = add_scalar(abs(randn({C}, seed + 11)), 0.5);
    Tensor gamma = randn({C}, seed + 1), beta = randn({C}, seed + 2);
    gradcheck(relu ? "batch_norm_relu" : "batch_norm",
              [rm, rv, training, relu](const V& v) mutable {
                  return relu ? batch_norm_relu(v[0], v[1], v[2], rm, rv, training)
                              : batch_norm(v[0], v[1], v[2], rm, rv, training);
              },
              {randn(shape, seed), gamma, beta}, 1e-6, 1e-5);
}
}  // namespace

GRADCHECK_TEST(batch_norm) {
    check_bn({6, 3}, true, false, 1);         // BatchNorm1d (N, C)
    check_bn({3, 2, 4}, true, false, 2);      // BatchNorm1d (N, C, L)
    check_bn({2, 3, 2, 3}, true, false, 3);   // BatchNorm2d
    check_bn({2, 3, 2, 3}, false, false, 4);  // eval: running statistics
}

GRADCHECK_TEST(batch_norm_relu) {
    check_bn({2, 3, 3, 3}, true, true, 5);
    check_bn({4, 3}, false, true, 6);
}

TEST(BatchNorm, TrainingValuesAndRunningStats) {
    // One channel, values 1, 2, 3, 4: mean 2.5, biased var 1.25, unbiased 5/3.
    Tensor x = Tensor::from_vector<double>({1, 2, 3, 4}, {4, 1});
    Tensor g = Tensor::from_vector<double>({2}, {1}), b = Tensor::from_vector<double>({0.5}, {1});
    Tensor rm = Tensor::zeros({1}, DType::f64), rv = Tensor::ones({1}, DType::f64);
    std::vector<double> y = batch_norm(x, g, b, rm, rv, true, 0.01, 1e-3).to_vector<double>();
    const double inv = 1 / std::sqrt(1.25 + 1e-3);
    EXPECT_NEAR(y[0], 2 * (1 - 2.5) * inv + 0.5, 1e-12);
    EXPECT_NEAR(y[3], 2 * (4 - 2.5) * inv + 0.5, 1e-12);
    EXPECT_NEAR(rm.item(), 0.01 * 2.5, 1e-12);
    EXPECT_NEAR(rv.item(), 0.99 + 0.01 * 5.0 / 3.0, 1e-12);
    // Eval uses the running statistics and leaves them alone.
    std::vector<double> ye = batch_norm(x, g, b, rm, rv, false).to_vector<double>();
    EXPECT_NEAR(ye[1], 2 * (2 - rm.item()) / std::sqrt(rv.item() + 1e-3) + 0.5, 1e-12);
    EXPECT_NEAR(rm.item(), 0.025, 1e-12);
    // Fused ReLU = relu(batch_norm) exactly.
    Tensor x2 = randn({2, 3, 4, 5}, 9, DType::f32), g2 = randn({3}, 10, DType::f32), b2 = randn({3}, 11, DType::f32);
    Tensor m1 = Tensor::zeros({3}), v1 = Tensor::ones({3}), m2 = Tensor::zeros({3}), v2 = Tensor::ones({3});
    EXPECT_EQ(batch_norm_relu(x2, g2, b2, m1, v1, true).to_vector<float>(),
              relu(batch_norm(x2, g2, b2, m2, v2, true)).to_vector<float>());
    EXPECT_THROW(batch_norm(Tensor::zeros({1, 3}), g2, b2, m1, v1, true), Error);  // one value per channel
    EXPECT_THROW(batch_norm(x2, randn({4}, 1, DType::f32), b2, m1, v1, true), Error);
}

GRADCHECK_TEST(smooth_l1) {
    Tensor p = randn({30}, 1), t = randn({30}, 2);
    for (int64_t i = 0; i < 30; ++i) {  // keep |p - t| away from the kinks at 0 and beta
        double d = std::abs(p.data<double>()[i] - t.data<double>()[i]);
        if (d < 1e-3 || std::abs(d - 0.5) < 1e-3) p.data<double>()[i] += 0.01;
    }
    gradcheck("smooth_l1", [](const V& v) { return smooth_l1(v[0], v[1], 0.5); }, {p, t});
    gradcheck("smooth_l1", [](const V& v) { return smooth_l1(v[0], v[1], 0.0); }, {p.clone(), t.clone()});
}

TEST(SmoothL1, ValuesAndNanTargets) {
    Tensor p = Tensor::from_vector<double>({0.0, 0.0, 0.0, 1.0}, {4});
    Tensor t = Tensor::from_vector<double>({0.05, -0.3, 2.0, std::nan("")}, {4});
    std::vector<double> l = smooth_l1(p, t, 1.0 / 9.0).to_vector<double>();
    EXPECT_NEAR(l[0], 0.5 * 0.05 * 0.05 * 9, 1e-12);
    EXPECT_NEAR(l[1], 0.3 - 0.5 / 9, 1e-12);
    EXPECT_NEAR(l[2], 2.0 - 0.5 / 9, 1e-12);
    EXPECT_EQ(l[3], 0.0);  // OpenPCDet: target = where(isnan(target), input, target)
    Tensor pg = p.clone().set_requires_grad();
    backward(sum(smooth_l1(pg, t, 1.0 / 9.0)));
    EXPECT_EQ(pg.grad().to_vector<double>()[3], 0.0);
}

GRADCHECK_TEST(sigmoid_focal_loss) {
    Tensor t = Tensor::from_vector<double>({1, 0, 0, 1, 0, 0.3, 0, 1}, {2, 4});
    gradcheck("sigmoid_focal_loss", [](const V& v) { return sigmoid_focal_loss(v[0], v[1], 0.25, 2.0); },
              {randn({2, 4}, 1, DType::f64, 3.0), t});
    gradcheck("sigmoid_focal_loss", [](const V& v) { return sigmoid_focal_loss(v[0], v[1], 0.5, 1.5); },
              {randn({2, 4}, 2, DType::f64, 2.0), t.clone()});
    // Integer gamma multiplies (0, 1, 3 besides OpenPCDet's 2); gamma < 1 goes through std::pow.
    for (double gamma : {0.0, 1.0, 3.0, 0.5})
        gradcheck("sigmoid_focal_loss", [gamma](const V& v) { return sigmoid_focal_loss(v[0], v[1], 0.25, gamma); },
                  {randn({2, 4}, 3, DType::f64, 2.0), t.clone()});
}

TEST(SigmoidFocalLoss, MatchesOpenPCDetFormula) {
    // OpenPCDet: alpha_w = t a + (1 - t)(1 - a); pt = t (1 - p) + (1 - t) p; loss = alpha_w pt^g bce.
    const std::vector<double> xs = {-3.0, -0.2, 0.0, 1.7, 25.0}, ts = {1, 0, 1, 0, 1};
    for (double gamma : {2.0, 3.0, 1.5}) {
        Tensor l = sigmoid_focal_loss(Tensor::from_vector<double>(xs, {5}), Tensor::from_vector<double>(ts, {5}),
                                      0.25, gamma);
        for (size_t i = 0; i < xs.size(); ++i) {
            const double x = xs[i], t = ts[i], p = 1 / (1 + std::exp(-x));
            const double bce = std::max(x, 0.0) - x * t + std::log1p(std::exp(-std::abs(x)));
            const double aw = t * 0.25 + (1 - t) * 0.75, pt = t * (1 - p) + (1 - t) * p;
            EXPECT_NEAR(l.data<double>()[i], aw * std::pow(pt, gamma) * bce, 1e-12) << i << " gamma " << gamma;
        }
    }
}

TEST(SigmoidFocalLoss, TargetsWithoutGradGetNoGradient) {
    // Training: targets never require grad, so no gradient is computed for them; the logits'
    // gradient is the same as when both require grad.
    Tensor x = randn({3, 5}, 1, DType::f32, 3.0), t = Tensor::zeros({3, 5}, DType::f32);
    t.data<float>()[2] = t.data<float>()[9] = 1.f;
    Tensor g = randn({3, 5}, 2, DType::f32);
    Tensor x1 = x.clone().set_requires_grad(), x2 = x.clone().set_requires_grad(), t2 = t.clone().set_requires_grad();
    backward(sigmoid_focal_loss(x1, t), g);
    backward(sigmoid_focal_loss(x2, t2), g);
    EXPECT_FALSE(t.grad().defined());
    EXPECT_TRUE(t2.grad().defined());
    EXPECT_EQ(x1.grad().to_vector<float>(), x2.grad().to_vector<float>());
}

GRADCHECK_TEST(binary_cross_entropy_with_logits) {
    Tensor t = Tensor::from_vector<double>({1, 0, 0.25, 1, 0, 0.9}, {6});
    gradcheck("binary_cross_entropy_with_logits", [](const V& v) { return binary_cross_entropy_with_logits(v[0], v[1]); },
              {randn({6}, 1, DType::f64, 3.0), t});
    Tensor big = Tensor::from_vector<float>({-100.f, 100.f}, {2}), tt = Tensor::from_vector<float>({1.f, 1.f}, {2});
    std::vector<float> l = binary_cross_entropy_with_logits(big, tt).to_vector<float>();
    EXPECT_NEAR(l[0], 100.f, 1e-4);  // stable for large |x|
    EXPECT_NEAR(l[1], 0.f, 1e-6);
}

GRADCHECK_TEST(cross_entropy) {
    Tensor t = Tensor::from_vector<int64_t>({2, 0, -1, 1}, {4});  // -1: ignored row
    gradcheck("cross_entropy", [t](const V& v) { return cross_entropy(v[0], t); }, {randn({4, 3}, 1, DType::f64, 2.0)});
}

TEST(CrossEntropy, ValuesAndErrors) {
    Tensor x = Tensor::from_vector<double>({1, 2, 3, 0, 0, 0}, {2, 3});
    Tensor t = Tensor::from_vector<int64_t>({2, 1}, {2});
    std::vector<double> l = cross_entropy(x, t).to_vector<double>();
    EXPECT_NEAR(l[0], std::log(std::exp(1) + std::exp(2) + std::exp(3)) - 3, 1e-12);
    EXPECT_NEAR(l[1], std::log(3.0), 1e-12);
    EXPECT_THROW(cross_entropy(x, Tensor::from_vector<int64_t>({3, 0}, {2})), Error);
    EXPECT_THROW(cross_entropy(x, Tensor::from_vector<int64_t>({0}, {1})), Error);
}

TEST(BatchNorm, RowsLayoutMatchesPlaneLayout) {
    // (N, C) runs the channel-vectorised loops; the same data as (1, C, N) runs the per-row lane
    // sums. Outputs, gradients and running statistics must agree. C = 37: not a multiple of 16.
    const int64_t N = 3000, C = 37;
    Tensor x = randn({N, C}, 1), g = randn({N, C}, 2), gamma = randn({C}, 3), beta = randn({C}, 4);
    Tensor m1 = Tensor::zeros({C}, DType::f64), v1 = Tensor::ones({C}, DType::f64);
    Tensor m2 = m1.clone(), v2 = v1.clone();
    for (bool training : {true, false}) {
        Tensor xa = x.clone().set_requires_grad(), xb = permute(x, {1, 0}).set_requires_grad();
        Tensor ya = batch_norm(xa, gamma, beta, m1, v1, training);
        Tensor yb = batch_norm(reshape(xb, {1, C, N}), gamma, beta, m2, v2, training);
        backward(ya, g);
        backward(yb, reshape(permute(g, {1, 0}), {1, C, N}));
        EXPECT_TENSOR_NEAR(ya, permute(reshape(yb, {C, N}), {1, 0}), 1e-10);
        EXPECT_TENSOR_NEAR(xa.grad(), permute(xb.grad(), {1, 0}), 1e-10);
        EXPECT_TENSOR_NEAR(m1, m2, 1e-12);
        EXPECT_TENSOR_NEAR(v1, v2, 1e-12);
    }
}

#ifdef _OPENMP
TEST(Determinism, BatchNormAndGatherDoNotDependOnThreadCount) {
    // Outputs and gradients are bit-identical with 1 thread and with the default team.
    const auto [a, b] = lsf::test::on_default_and_one_thread([] {
        Tensor x = randn({2, 64, 40, 40}, 1, DType::f32).set_requires_grad();
        Tensor gamma = Tensor::ones({64}).set_requires_grad(), beta = Tensor::zeros({64}).set_requires_grad();
        Tensor rm = Tensor::zeros({64}), rv = Tensor::ones({64});
        Tensor idx = Tensor::from_vector<int64_t>(std::vector<int64_t>(2 * 64 * 40 * 40, 3), {2, 64, 40, 40});
        Tensor y = batch_norm_relu(x, gamma, beta, rm, rv, true);
        Tensor z = gather(y, 3, idx);  // every column gathers element 3: the backward accumulates 40 terms
        backward(z, randn(z.shape(), 2, DType::f32));
        return std::vector<Tensor>{y, x.grad(), gamma.grad(), rm, rv};
    });
    EXPECT_EQ(a, b);
}
#endif
