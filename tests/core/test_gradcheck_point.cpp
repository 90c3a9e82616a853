// Float64 central-difference gradient checks of the point ops (group_gather, bilinear_interpolate), their
// forward values against hand computations (zero rows for index -1; OpenPCDet's border clamping),
// and the backward's independence of the thread count.
#include "tests/test_util.h"

using namespace lsf;
using test::gradcheck;
using test::randn;
using V = std::vector<Tensor>;

GRADCHECK_TEST(group_gather) {
    // Repeated rows (padding), a never-used row and -1 (empty ball) entries.
    Tensor idx = Tensor::from_vector<int64_t>({2, 0, 2, -1, 4, 2, -1, 0}, {8});
    gradcheck("group_gather", [idx](const V& v) { return group_gather(v[0], idx); }, {randn({5, 3}, 1)});
}

TEST(GroupGather, ForwardZeroRowsAndAdjoint) {
    Tensor x = randn({4, 2}, 3);
    Tensor idx = Tensor::from_vector<int64_t>({3, -1, 3, 1}, {4});
    Tensor y = group_gather(x, idx);
    const double* px = x.data<double>();
    const double* py = y.data<double>();
    EXPECT_EQ(py[0], px[6]);
    EXPECT_EQ(py[1], px[7]);
    EXPECT_EQ(py[2], 0.0);
    EXPECT_EQ(py[3], 0.0);
    EXPECT_EQ(py[6], px[2]);
    // The gradient of row 3 is the sum of output rows 0 and 2; rows 0 and 2 of x get nothing.
    x.set_requires_grad(true);
    Tensor g = Tensor::from_vector<double>({1, 2, 10, 20, 100, 200, 1000, 2000}, {4, 2});
    backward(group_gather(x, idx), g);
    EXPECT_EQ(x.grad().to_vector<double>(), (std::vector<double>{0, 0, 1000, 2000, 0, 0, 101, 202}));
    Tensor bad = Tensor::from_vector<int64_t>({4}, {1});
    EXPECT_NE(test::error_of([&] { group_gather(x, bad); }).find("out of range"), std::string::npos);
}

GRADCHECK_TEST(bilinear_interpolate) {
    // Two frames; points inside, on a pixel, and outside each border (clamped corners).
    Tensor map = randn({2, 3, 4, 5}, 5);
    Tensor xy = Tensor::from_vector<double>({1.3, 2.6, 0.0, 0.0, 3.7, 2.2, -0.6, 1.4, 4.5, 3.5, 2.25, -1.2, 6.0, 1.0},
                                            {7, 2});
    std::vector<int64_t> cnt = {3, 4};
    gradcheck("bilinear_interpolate", [xy, cnt](const V& v) { return bilinear_interpolate(v[0], xy, cnt); }, {map});
}

TEST(BilinearInterpolate, InteriorIsBilinearAndBordersFollowUpstreamClamping) {
    const int64_t H = 3, W = 4;
    Tensor map = randn({1, 2, H, W}, 7);
    auto at = [&](int64_t c, int64_t y, int64_t x) { return map.data<double>()[(c * H + y) * W + x]; };
    // interior (1.25, 0.5), a pixel (0, 0), the last column (x = W - 1), beyond it, before the first
    // column, and below the last row.
    Tensor xy = Tensor::from_vector<double>({1.25, 0.5, 0.0, 0.0, 3.0, 1.0, 3.5, 1.0, -0.5, 1.0, 2.0, 2.5}, {6, 2});
    Tensor out = bilinear_interpolate(map, xy, {6});
    auto o = [&](int64_t n, int64_t c) { return out.data<double>()[n * 2 + c]; };
    for (int64_t c = 0; c < 2; ++c) {
        const double interior = 0.75 * 0.5 * at(c, 0, 1) + 0.75 * 0.5 * at(c, 1, 1) + 0.25 * 0.5 * at(c, 0, 2) +
                                0.25 * 0.5 * at(c, 1, 2);
        EXPECT_NEAR(o(0, c), interior, 1e-12);
        EXPECT_NEAR(o(1, c), at(c, 0, 0), 1e-12);
        // Upstream clamps x0 = x1 = W - 1 there, and the weights (x1 - x) + (x - x0) cancel: zero, not the
        // pixel value. The same holds on and beyond every border.
        EXPECT_NEAR(o(2, c), 0.0, 1e-12);
        EXPECT_NEAR(o(3, c), 0.0, 1e-12);
        EXPECT_NEAR(o(4, c), 0.0, 1e-12);
        EXPECT_NEAR(o(5, c), 0.0, 1e-12);
    }
    EXPECT_NE(std::abs(at(0, 1, 3)), 0.0);
    EXPECT_NE(test::error_of([&] { bilinear_interpolate(map, xy, {5}); }), "");
}

#ifdef _OPENMP
TEST(PointOps, BackwardIndependentOfThreads) {
    auto run = [] {
        Tensor x = randn({300, 70}, 9, DType::f32);
        x.set_requires_grad(true);
        std::vector<int64_t> iv(5000);
        for (size_t k = 0; k < iv.size(); ++k) iv[k] = int64_t((k * 7919) % 301) - 1;
        backward(sum(mul(group_gather(x, Tensor::from_vector<int64_t>(iv, {5000})), randn({5000, 70}, 10, DType::f32))));
        Tensor map = randn({1, 300, 20, 20}, 11, DType::f32);
        map.set_requires_grad(true);
        Tensor xy = randn({400, 2}, 12, DType::f32, 6.0);
        for (int64_t i = 0; i < xy.numel(); ++i) xy.data<float>()[i] += 10.f;
        backward(sum(mul(bilinear_interpolate(map, xy, {400}), randn({400, 300}, 13, DType::f32))));
        return std::vector<Tensor>{x.grad(), map.grad()};
    };
    auto r = test::on_default_and_one_thread(run);
    EXPECT_EQ(r.first, r.second);
}
#endif
