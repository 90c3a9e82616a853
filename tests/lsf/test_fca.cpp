// Tests of FCA (detectors/lsf/fca.h): safe_sqrt's zero gradient, the roi_pooled and roi_mask
// values against brute-force loops, the footprint rule (inclusive integer bounds, clipping to the
// map, heading ignored), and float64 central-difference gradient checks of both modes, including
// teacher == student where the gradient must be exactly 0 and finite.
#include <gtest/gtest.h>

#include <cmath>

#include "detectors/lsf/fca.h"
#include "lib/ops/ops.h"
#include "tests/lsf/lsf_test_util.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::det;
using lsf::test::all_finite_and_zero;
using lsf::test::gradcheck;
using lsf::test::make_rois;
using lsf::test::randn;

namespace {

// 1 m pixels (voxel 0.125 m, stride 8), map origin (0, -2): exact pixel bounds in float.
sparse::GridInfo unit_grid() { return sparse::make_grid_info({0, -2, -3, 8, 4, 1}, {0.125, 0.125, 0.125}, 8); }

}  // namespace

TEST(Fca, SafeSqrtHasZeroGradientAtZero) {
    Tensor x = Tensor::zeros({5}, DType::f64);
    x.set_requires_grad(true);
    lsf::backward(safe_sqrt(sum(mul(x, x))));
    EXPECT_TRUE(all_finite_and_zero(x.grad()));
    // The plain composite gives 0 * inf = NaN there: what safe_sqrt exists to avoid.
    Tensor y = Tensor::zeros({5}, DType::f64);
    y.set_requires_grad(true);
    lsf::backward(sqrt(sum(mul(y, y))));
    EXPECT_FALSE(std::isfinite(y.grad().data<double>()[0]));
    // Away from 0 it is the ordinary norm: value and gradient x / |x|.
    Tensor z = Tensor::from_vector<double>({3, -4}, {2});
    z.set_requires_grad(true);
    Tensor n = safe_sqrt(sum(mul(z, z)));
    EXPECT_DOUBLE_EQ(n.item(), 5.0);
    lsf::backward(n);
    EXPECT_DOUBLE_EQ(z.grad().data<double>()[0], 0.6);
    EXPECT_DOUBLE_EQ(z.grad().data<double>()[1], -0.8);
}

TEST(Fca, RoiPooledIsMeanFrobeniusNorm) {
    const int64_t B = 2, R = 3, C = 4, G = 2;
    Tensor pt = randn({B * R, C, G, G}, 1), ps = randn({B * R, C, G, G}, 2);
    double expect = 0;
    for (int64_t n = 0; n < B * R; ++n) {
        double s = 0;
        for (int64_t i = 0; i < C * G * G; ++i) {
            const double d = ps.data<double>()[n * C * G * G + i] - pt.data<double>()[n * C * G * G + i];
            s += d * d;
        }
        expect += std::sqrt(s);
    }
    EXPECT_NEAR(fca_roi_pooled(pt, ps, B).item(), expect / double(B * R), 1e-12);
    EXPECT_NE(lsf::test::error_of([&] { fca_roi_pooled(pt, ps, 4); }), "");  // 6 rows are not 4 frames
}

TEST(Fca, RoiPooledGradcheck) {
    const int64_t B = 2, R = 2;
    Tensor pt = randn({B * R, 3, 2, 2}, 3);
    gradcheck("fca_roi_pooled", [&](const std::vector<Tensor>& in) { return fca_roi_pooled(pt, in[0], B); },
              {randn({B * R, 3, 2, 2}, 4)});
}

TEST(Fca, RoiPooledTeacherEqualsStudent) {
    const int64_t B = 2, R = 2;
    Tensor pt = randn({B * R, 3, 2, 2}, 5);
    Tensor ps = pt.clone();
    ps.set_requires_grad(true);
    Tensor loss = fca_roi_pooled(pt, ps, B);
    EXPECT_EQ(loss.item(), 0.0);
    lsf::backward(loss);
    EXPECT_TRUE(all_finite_and_zero(ps.grad()));
    // Central differences agree there (|+e| = |-e|), and with one ROI equal and the others not.
    gradcheck("fca_roi_pooled_equal", [&](const std::vector<Tensor>& in) { return fca_roi_pooled(pt, in[0], B); },
              {pt.clone()});
    Tensor mixed = randn({B * R, 3, 2, 2}, 6);
    std::copy(pt.data<double>(), pt.data<double>() + 12, mixed.data<double>());  // ROI 0 equal
    gradcheck("fca_roi_pooled_mixed", [&](const std::vector<Tensor>& in) { return fca_roi_pooled(pt, in[0], B); },
              {mixed});
    // f32 too: no NaN, gradient exactly 0.
    Tensor pt32 = pt.to(DType::f32), ps32 = pt.to(DType::f32);
    ps32.set_requires_grad(true);
    lsf::backward(fca_roi_pooled(pt32, ps32, B));
    EXPECT_TRUE(all_finite_and_zero(ps32.grad()));
}

TEST(Fca, TeacherGetsNoGradient) {
    Tensor pt = randn({2, 3}, 7), ps = randn({2, 3}, 8);
    pt.set_requires_grad(true);
    ps.set_requires_grad(true);
    lsf::backward(fca_roi_pooled(pt, ps, 1));
    EXPECT_FALSE(pt.grad().defined());
    EXPECT_TRUE(ps.grad().defined());
}

TEST(Fca, RoiFootprintsFollowTheIntegerBoundRule) {
    const int64_t H = 6, W = 8;
    // Frame 0: x1 = 1, x2 = 3 (columns 1..3 inclusive), y1 = 2, y2 = 3 (rows 2, 3): 6 pixels.
    //          and the same box turned by 1 rad: heading is ignored, so the same 6 pixels again.
    // Frame 1: x in [6, 9] clipped to columns 6, 7; y in [-0.5, 0.5] -> row 0: 2 pixels.
    //          and x in [1.5, 2.5] -> column 2 only; y in [3.25, 3.75] -> no row: empty, no effect.
    Rois rois = make_rois(2, 2, {2, 0.5f, 0, 2, 1, 1, 0,      2, 0.5f, 0, 2, 1, 1, 1,
                                 7.5f, -2, 0, 3, 1, 1, 0,     2, 1.5f, 0, 1, 0.5f, 1, 0});
    const std::vector<double> m = fca_roi_footprints(rois, unit_grid(), H, W);
    std::vector<double> expect(size_t(2 * H * W), 0.0);
    for (int j = 2; j <= 3; ++j)
        for (int i = 1; i <= 3; ++i) expect[size_t(j * W + i)] = 2.0 / 6.0;
    for (int i = 6; i <= 7; ++i) expect[size_t(H * W + i)] = 0.5;
    ASSERT_EQ(m.size(), expect.size());
    for (size_t k = 0; k < m.size(); ++k) EXPECT_NEAR(m[k], expect[k], 1e-15) << "pixel " << k;
}

TEST(Fca, RoiMaskValueAndGradcheck) {
    const int64_t B = 2, C = 3, H = 6, W = 8;
    Rois rois = make_rois(B, 2, {2, 0.5f, 0, 2, 1, 1, 0,   4, 1, 0, 3.2f, 2.4f, 1, 0.3f,
                                 7.5f, -2, 0, 3, 1, 1, 0,  1, 2, 0, 1.5f, 3, 1, 0});
    const sparse::GridInfo g = unit_grid();
    Tensor ft = randn({B, C, H, W}, 9), fs = randn({B, C, H, W}, 10);
    const std::vector<double> m = fca_roi_footprints(rois, g, H, W);
    double expect = 0;
    for (int64_t b = 0; b < B; ++b)
        for (int64_t p = 0; p < H * W; ++p) {
            double s = 0;
            for (int64_t c = 0; c < C; ++c) {
                const int64_t k = (b * C + c) * H * W + p;
                s += (fs.data<double>()[k] - ft.data<double>()[k]) * (fs.data<double>()[k] - ft.data<double>()[k]);
            }
            expect += std::sqrt(s) * m[size_t(b * H * W + p)];
        }
    EXPECT_NEAR(fca_roi_mask(ft, fs, rois, g).item(), expect / double(B * 2), 1e-12);
    EXPECT_GT(expect, 0.0);
    gradcheck("fca_roi_mask", [&](const std::vector<Tensor>& in) { return fca_roi_mask(ft, in[0], rois, g); }, {fs});
    // Teacher == student: loss 0, gradient exactly 0 and finite, central differences agree.
    Tensor same = ft.clone();
    same.set_requires_grad(true);
    Tensor loss = fca_roi_mask(ft, same, rois, g);
    EXPECT_EQ(loss.item(), 0.0);
    lsf::backward(loss);
    EXPECT_TRUE(all_finite_and_zero(same.grad()));
    gradcheck("fca_roi_mask_equal", [&](const std::vector<Tensor>& in) { return fca_roi_mask(ft, in[0], rois, g); },
              {ft.clone()});
}

TEST(Fca, RoiMaskRejectsPaddedOrMismatchedRois) {
    Rois rois = make_rois(1, 2, {2, 0.5f, 0, 2, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0});
    rois.count[0] = 1;
    Tensor f = randn({1, 2, 6, 8}, 11);
    EXPECT_NE(lsf::test::error_of([&] { fca_roi_mask(f, f, rois, unit_grid()); }).find("1 of 2 shared ROIs"),
              std::string::npos);
    Tensor f2 = randn({2, 2, 6, 8}, 12);
    rois.count[0] = 2;
    EXPECT_NE(lsf::test::error_of([&] { fca_roi_mask(f2, f2, rois, unit_grid()); }), "");
}
