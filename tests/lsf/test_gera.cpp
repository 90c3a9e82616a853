// Tests of GERA (detectors/lsf/gera.h): the compact form equals the reference code's explicit
// cost-matrix form to 1e-10 on random float64 inputs (every option), both equal the defining
// quadruple sum on N = 4, the plan's structure (R_ii = 2, symmetric, sums to 1, heading
// wrapping), a float64 central-difference gradient check w.r.t. the student embeddings, a zero
// embedding row staying finite, and the error for negative embeddings.
#include <gtest/gtest.h>

#include <cmath>

#include "detectors/lsf/gera.h"
#include "lib/ops/ops.h"
#include "tests/lsf/gera_oracle.h"
#include "tests/lsf/lsf_test_util.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::det;
using namespace lsf::test;

namespace {

// Mean over frames of the oracle's frame loss (explicit or quadruple form).
double oracle_loss(const Tensor& fs, const Tensor& ft, const Rois& rois, const GeraOptions& o, bool quadruple) {
    const int n = int(rois.num_rois), d = int(fs.size(1));
    double s = 0;
    for (int64_t b = 0; b < rois.batch; ++b) {
        const Mat as = oracle_cosine(fs.data<double>() + b * n * d, n, d);
        const Mat at = oracle_cosine(ft.data<double>() + b * n * d, n, d);
        const Mat t = oracle_plan(rois.box(b, 0), n, o.lambda, o.eps, o.normalize_plan, o.wrap_heading);
        s += quadruple ? oracle_quadruple(as, at, t, n) : oracle_explicit(as, at, t, n);
    }
    return s / double(rois.batch);
}

}  // namespace

TEST(Gera, CompactEqualsExplicitCostMatrixForm) {
    const int64_t B = 3, R = 16, D = 8;
    const Rois rois = random_rois(B, R, 1);
    const Tensor fs = positive_embeddings(B * R, D, 2, 0.0), ft = positive_embeddings(B * R, D, 3, 0.0);
    for (int variant = 0; variant < 4; ++variant) {
        GeraOptions o;
        o.normalize_plan = variant != 1;
        o.wrap_heading = variant == 2;
        if (variant == 3) {
            o.lambda = 2.5;
            o.eps = 0.5;
        }
        SCOPED_TRACE(variant);
        const double got = gera_loss(fs, ft, rois, o).item();
        const double want = oracle_loss(fs, ft, rois, o, false);
        EXPECT_NEAR(got, want, 1e-10 * std::max(1.0, std::abs(want)));
        EXPECT_GT(std::abs(want), 1e-6);
    }
}

TEST(Gera, BothFormsEqualTheQuadrupleSum) {
    const int64_t B = 2, R = 4, D = 5;
    const Rois rois = random_rois(B, R, 4);
    const Tensor fs = positive_embeddings(B * R, D, 5), ft = positive_embeddings(B * R, D, 6);
    for (bool normalize : {true, false}) {
        GeraOptions o;
        o.normalize_plan = normalize;
        const double quad = oracle_loss(fs, ft, rois, o, true);
        EXPECT_NEAR(oracle_loss(fs, ft, rois, o, false), quad, 1e-10 * std::max(1.0, std::abs(quad)));
        EXPECT_NEAR(gera_loss(fs, ft, rois, o).item(), quad, 1e-10 * std::max(1.0, std::abs(quad)));
    }
}

TEST(Gera, PlanStructure) {
    // Two boxes differing by 3 m in x, 1 m in length and heading pi - 0.1 vs -pi + 0.1.
    const std::vector<float> boxes{0, 0, 0, 4, 2, 1.5f, float(M_PI - 0.1), 3, 0, 0, 5, 2, 1.5f, float(-M_PI + 0.1)};
    GeraOptions o;
    o.normalize_plan = false;
    std::vector<double> r = gera_plan(boxes.data(), 2, o);
    EXPECT_DOUBLE_EQ(r[0], 2.0);  // I + 1 / (0 + 1)
    EXPECT_DOUBLE_EQ(r[3], 2.0);
    EXPECT_EQ(r[1], r[2]);
    const double raw = double(float(M_PI - 0.1)) - double(float(-M_PI + 0.1));  // unwrapped: ~2 pi - 0.2
    EXPECT_NEAR(r[1], 1.0 / (3 + 1 + raw + 1), 1e-12);
    o.wrap_heading = true;
    r = gera_plan(boxes.data(), 2, o);
    EXPECT_NEAR(r[1], 1.0 / (3 + 1 + (2 * M_PI - raw) + 1), 1e-6);  // wrapped: ~0.2
    o.normalize_plan = true;
    r = gera_plan(boxes.data(), 2, o);
    EXPECT_NEAR(r[0] + r[1] + r[2] + r[3], 1.0, 1e-15);
}

TEST(Gera, GradcheckStudentEmbeddings) {
    const int64_t B = 2, R = 5, D = 4;
    const Rois rois = random_rois(B, R, 7);
    const Tensor ft = positive_embeddings(B * R, D, 8);
    for (bool normalize : {true, false}) {
        GeraOptions o;
        o.normalize_plan = normalize;
        gradcheck("gera_loss", [&](const std::vector<Tensor>& in) { return gera_loss(in[0], ft, rois, o); },
                  {positive_embeddings(B * R, D, 9)}, 1e-6, 1e-5);
    }
    // The teacher side is a constant.
    Tensor fs = positive_embeddings(B * R, D, 10), ft2 = ft.clone();
    fs.set_requires_grad(true);
    ft2.set_requires_grad(true);
    lsf::backward(gera_loss(fs, ft2, rois));
    EXPECT_TRUE(fs.grad().defined());
    EXPECT_FALSE(ft2.grad().defined());
}

TEST(Gera, ZeroEmbeddingRowStaysFinite) {
    const int64_t B = 1, R = 4, D = 3;
    const Rois rois = random_rois(B, R, 11);
    Tensor fs = positive_embeddings(B * R, D, 12), ft = positive_embeddings(B * R, D, 13);
    for (int k = 0; k < D; ++k) fs.data<double>()[D + k] = 0.0;  // ROI 1: an all-zero (dead ReLU) row
    fs.set_requires_grad(true);
    Tensor loss = gera_loss(fs, ft, rois);
    EXPECT_TRUE(std::isfinite(loss.item()));
    lsf::backward(loss);
    for (int64_t i = 0; i < fs.numel(); ++i) EXPECT_TRUE(std::isfinite(fs.grad().data<double>()[i])) << i;
    // Its edges are 0 (cosine with max(|f_i||f_j|, 1e-8)), as the oracle says.
    GeraOptions o;
    EXPECT_NEAR(loss.item(), oracle_loss(fs.detach(), ft, rois, o, false), 1e-10);
}

TEST(Gera, RejectsNegativeEmbeddingsAndBadShapes) {
    const Rois rois = random_rois(1, 3, 14);
    Tensor ft = positive_embeddings(3, 2, 15);
    Tensor fs = Tensor::from_vector<double>({1, 0, -1, 0, 1, 1}, {3, 2});  // rows 0 and 1 at cos -1
    EXPECT_NE(error_of([&] { gera_loss(fs, ft, rois); }).find("non-negative"), std::string::npos);
    EXPECT_NE(error_of([&] { gera_loss(positive_embeddings(4, 2, 16), positive_embeddings(4, 2, 17), rois); }), "");
}
