// bilinear_sample (lib/ops/ops_sample.cpp): the float64 gradient check, values against the
// bilinear formula written out point by point (grid_sample, zeros padding), exact pixels at
// integer positions, the adjoint identity <sample(x), g> = <x, dx>, thread-count independence of
// the backward (many rows accumulating into one map) and input errors.
#include <cmath>

#include "lib/core/rng.h"
#include "tests/test_util.h"

using namespace lsf;
using test::gradcheck;
using test::randn;
using V = std::vector<Tensor>;

namespace {

// Points spread over and beyond a W x H map (some taps outside on every side).
void random_points(int64_t n, int64_t H, int64_t W, uint64_t seed, std::vector<double>* px, std::vector<double>* py) {
    Rng rng(seed);
    for (int64_t k = 0; k < n; ++k) {
        px->push_back(rng.uniform(-1.5, double(W) + 0.5));
        py->push_back(rng.uniform(-1.5, double(H) + 0.5));
    }
}

// sum over the in-map neighbours (xx, yy) of (1 - |px - xx|)(1 - |py - yy|) x[yy, xx].
double bilinear_ref(const double* plane, int64_t H, int64_t W, double px, double py) {
    double acc = 0;
    for (int64_t yy = int64_t(std::floor(py)); yy <= int64_t(std::floor(py)) + 1; ++yy)
        for (int64_t xx = int64_t(std::floor(px)); xx <= int64_t(std::floor(px)) + 1; ++xx)
            if (xx >= 0 && xx < W && yy >= 0 && yy < H)
                acc += (1 - std::abs(px - double(xx))) * (1 - std::abs(py - double(yy))) * plane[yy * W + xx];
    return acc;
}

}  // namespace

GRADCHECK_TEST(bilinear_sample) {
    // The op is linear in x: central differences are exact up to rounding.
    std::vector<double> px, py;
    random_points(3 * 4, 5, 6, 1, &px, &py);
    const std::vector<int64_t> frame{1, 0, 1};
    gradcheck("bilinear_sample", [&](const V& v) { return bilinear_sample(v[0], frame, px, py); },
              {randn({2, 3, 5, 6}, 2)});
}

TEST(BilinearSample, ValuesMatchTheFormulaAndIntegerPointsArePixels) {
    const int64_t B = 2, C = 3, H = 7, W = 9, N = 5, P = 6;
    Tensor x = randn({B, C, H, W}, 3);
    std::vector<double> px, py;
    random_points(N * P, H, W, 4, &px, &py);
    px[0] = 4, py[0] = 2;     // an exact pixel
    px[1] = W - 1, py[1] = 0;  // the last column: its right neighbours are outside
    const std::vector<int64_t> frame{0, 1, 1, 0, 1};
    const Tensor y = bilinear_sample(x, frame, px, py);
    ASSERT_EQ(y.shape(), (Shape{N, C, P}));
    const double* xd = x.data<double>();
    for (int64_t n = 0; n < N; ++n)
        for (int64_t c = 0; c < C; ++c)
            for (int64_t p = 0; p < P; ++p) {
                const double ref = bilinear_ref(xd + (frame[size_t(n)] * C + c) * H * W, H, W, px[size_t(n * P + p)],
                                                py[size_t(n * P + p)]);
                EXPECT_NEAR(y.data<double>()[(n * C + c) * P + p], ref, 1e-12) << n << " " << c << " " << p;
            }
    for (int64_t c = 0; c < C; ++c) {
        EXPECT_EQ(y.data<double>()[c * P + 0], xd[(0 * C + c) * H * W + 2 * W + 4]);
        EXPECT_EQ(y.data<double>()[c * P + 1], xd[(0 * C + c) * H * W + W - 1]);
    }
    // f32 follows the same rule.
    const Tensor yf = bilinear_sample(x.to(DType::f32), frame, px, py);
    EXPECT_TENSOR_NEAR(yf, y, 1e-5);
}

TEST(BilinearSample, BackwardIsTheAdjoint) {
    const int64_t B = 2, C = 4, H = 6, W = 5, N = 7, P = 9;
    Tensor x = randn({B, C, H, W}, 5).set_requires_grad();
    std::vector<double> px, py;
    random_points(N * P, H, W, 6, &px, &py);
    const std::vector<int64_t> frame{0, 0, 1, 0, 1, 1, 0};
    const Tensor y = bilinear_sample(x, frame, px, py);
    const Tensor g = randn(y.shape(), 7);
    backward(y, g);
    ASSERT_TRUE(x.grad().defined());
    const double lhs = sum(mul(y, g)).item(), rhs = sum(mul(x.detach(), x.grad())).item();
    EXPECT_NEAR(lhs, rhs, 1e-10 * (1 + std::abs(lhs)));
}

#ifdef _OPENMP
TEST(Determinism, BilinearSampleDoesNotDependOnThreadCount) {
    // 256 rows of 49 points on 2 frames of a 64 x 40 x 40 map: every map pixel gathers many terms.
    const auto [a, b] = lsf::test::on_default_and_one_thread([] {
        Tensor x = randn({2, 64, 40, 40}, 8, DType::f32).set_requires_grad();
        std::vector<double> px, py;
        random_points(256 * 49, 40, 40, 9, &px, &py);
        std::vector<int64_t> frame(256);
        for (size_t n = 0; n < frame.size(); ++n) frame[n] = int64_t(n % 2);
        Tensor y = bilinear_sample(x, frame, px, py);
        backward(y, randn(y.shape(), 10, DType::f32));
        return std::vector<Tensor>{y, x.grad()};
    });
    EXPECT_EQ(a, b);
}
#endif

TEST(BilinearSample, Errors) {
    const Tensor x = Tensor::zeros({1, 2, 3, 3});
    EXPECT_NE(test::error_of([&] { bilinear_sample(x, {1}, {0.5}, {0.5}); }).find("frame 1 of 1"), std::string::npos);
    EXPECT_THROW(bilinear_sample(x, {0, 0}, {0.5, 1, 2}, {0.5, 1, 2}), Error);  // 3 points for 2 rows
    EXPECT_THROW(bilinear_sample(x, {0}, {0.5}, {}), Error);
    EXPECT_THROW(bilinear_sample(Tensor::zeros({2, 3, 3}), {0}, {0.5}, {0.5}), Error);
}
