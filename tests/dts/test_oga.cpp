// Tests of DTS's object graph alignment (detectors/dts/oga.h): the box kernel against literal
// values, the IoU matching, the loss on 3 objects against a hand computation written with plain
// loops (trace(F^T A F) summed element by element), the batch average and upstream's zero rule, a
// float64 central-difference check of the student features' gradient, and no gradient to the
// teacher.
#include <gtest/gtest.h>

#include <cmath>

#include "detectors/dts/oga.h"
#include "lib/autograd/autograd.h"
#include "lib/core/rng.h"
#include "lib/ops/ops.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::det;
using namespace lsf::test;

namespace {

// Three cars a few metres apart (x y z dx dy dz heading), and the same seen slightly moved.
const std::vector<float> kTeacherBoxes = {10, 0, -1, 4, 1.8f, 1.5f, 0.1f,   //
                                          16, 3, -1, 4.2f, 1.9f, 1.6f, 1.5f,  //
                                          22, -4, -1, 3.8f, 1.7f, 1.5f, -0.3f};
const std::vector<float> kStudentBoxes = {10.3f, 0.2f, -1, 4.1f, 1.8f, 1.5f, 0.15f,  //
                                          16.2f, 2.8f, -1.1f, 4, 1.9f, 1.6f, 1.45f,  //
                                          21.7f, -4.1f, -1, 3.9f, 1.7f, 1.4f, -0.2f};

std::vector<double> features(int64_t n, int64_t c, uint64_t seed) {
    Rng r(seed);
    std::vector<double> v(size_t(n * c));
    for (double& x : v) x = r.uniform(-1, 1);
    return v;
}

// One frame's OGA terms by hand, pairs i <-> i: normalise, reweight, A, the three terms.
struct Hand {
    double inter, glr, obj, loss;
};
Hand hand_oga(std::vector<double> fa, std::vector<double> fb, const std::vector<float>& sa,
              const std::vector<float>& sb, const std::vector<float>& ba, const std::vector<float>& bb, int64_t c,
              const OgaOptions& o) {
    const int64_t n = int64_t(sa.size());
    const double w[7] = {1, 1, 1, 5, 5, 5, 20};
    auto prep = [&](std::vector<double>& f, const std::vector<float>& s) {
        for (int64_t i = 0; i < n; ++i) {
            double nn = 0;
            for (int64_t k = 0; k < c; ++k) nn += f[size_t(i * c + k)] * f[size_t(i * c + k)];
            for (int64_t k = 0; k < c; ++k) f[size_t(i * c + k)] = f[size_t(i * c + k)] / std::sqrt(nn) * s[size_t(i)];
        }
    };
    prep(fa, sa);
    prep(fb, sb);
    auto adj = [&](const std::vector<float>& b, int64_t i, int64_t j) {
        double d = 0;
        for (int k = 0; k < 7; ++k) d += w[k] * std::pow(double(b[size_t(i * 7 + k)]) - double(b[size_t(j * 7 + k)]), 2);
        return std::exp(-d / (o.temperature * o.temperature));
    };
    double fro = 0, ga = 0, gb = 0, obj = 0;
    for (int64_t i = 0; i < n; ++i)
        for (int64_t j = 0; j < n; ++j) fro += std::pow(adj(ba, i, j) - adj(bb, i, j), 2);
    for (int64_t k = 0; k < c; ++k)  // diag(F^T A F) summed
        for (int64_t m = 0; m < n; ++m)
            for (int64_t q = 0; q < n; ++q) {
                ga += fa[size_t(m * c + k)] * adj(ba, m, q) * fa[size_t(q * c + k)];
                gb += fb[size_t(m * c + k)] * adj(bb, m, q) * fb[size_t(q * c + k)];
            }
    for (int64_t i = 0; i < n; ++i) {
        double d = 0;
        for (int64_t k = 0; k < c; ++k) d += fa[size_t(i * c + k)] * fb[size_t(i * c + k)];
        obj += std::exp(-d) / double(n);
    }
    Hand h{std::sqrt(fro), std::abs(ga - gb) / double(n * n), obj, 0};
    const double g = 1 - o.glr_weight;  // DTS: gamma
    h.loss = (h.inter * g + h.glr * (1 - g)) * o.inter_graph_weight + h.obj * o.object_weight;
    return h;
}

OgaObjects objects(const std::vector<double>& f, int64_t c, const std::vector<float>& boxes,
                   const std::vector<float>& scores) {
    return OgaObjects{Tensor::from_vector<double>(f, {int64_t(scores.size()), c}), boxes, scores};
}

}  // namespace

TEST(Oga, BoxGraphLiteral) {
    // Centres 5 m apart (3-4-5), same size and heading: exp(-25 / 13^2); heading 0.5 apart: 20 * 0.25.
    const std::vector<double> a = box_graph({0, 0, 0, 4, 2, 1.5f, 0, 3, 4, 0, 4, 2, 1.5f, 0.5f}, 13.0);
    ASSERT_EQ(a.size(), 4u);
    EXPECT_DOUBLE_EQ(a[0], 1.0);
    EXPECT_DOUBLE_EQ(a[3], 1.0);
    EXPECT_NEAR(a[1], std::exp(-(25.0 + 5.0) / 169.0), 1e-15);
    EXPECT_DOUBLE_EQ(a[1], a[2]);
}

TEST(Oga, MatchingByIou) {
    // Teacher rows reversed plus one far away: student i matches teacher 2 - i; a student box with
    // no overlap is left out.
    std::vector<float> t;
    for (int i = 2; i >= 0; --i) t.insert(t.end(), kTeacherBoxes.begin() + i * 7, kTeacherBoxes.begin() + i * 7 + 7);
    t.insert(t.end(), {40, 10, -1, 4, 1.8f, 1.5f, 0});
    std::vector<float> s = kStudentBoxes;
    s.insert(s.end(), {5, -10, -1, 4, 1.8f, 1.5f, 0});
    const auto pairs = oga_match(s, t, 0.1);
    ASSERT_EQ(pairs.size(), 3u);
    for (int64_t i = 0; i < 3; ++i) {
        EXPECT_EQ(pairs[size_t(i)].first, i);
        EXPECT_EQ(pairs[size_t(i)].second, 2 - i);
    }
    EXPECT_TRUE(oga_match(s, t, 0.999).empty());
}

TEST(Oga, ThreeObjectsAgainstHandComputation) {
    const int64_t c = 5;
    const std::vector<double> fa = features(3, c, 1), fb = features(3, c, 2);
    const std::vector<float> sa = {1.5f, -0.4f, 2.0f}, sb = {1.2f, 0.3f, 1.8f};  // raw logits, as upstream
    for (bool reweight : {true, false}) {
        OgaOptions o;
        o.reweight = reweight;
        const OgaTerms t = oga_loss({objects(fa, c, kStudentBoxes, sa)}, {objects(fb, c, kTeacherBoxes, sb)}, o);
        const std::vector<float> one(3, 1.f);
        const Hand h = hand_oga(fa, fb, reweight ? sa : one, reweight ? sb : one, kStudentBoxes, kTeacherBoxes, c, o);
        EXPECT_EQ(t.matched, 3);
        EXPECT_NEAR(t.inter_graph, h.inter, 1e-12 * h.inter);
        EXPECT_NEAR(t.glr, h.glr, 1e-12 * (1 + h.glr));
        EXPECT_NEAR(t.object, h.obj, 1e-12 * (1 + h.obj));
        EXPECT_NEAR(t.loss.item(), h.loss, 1e-12 * (1 + h.loss));
        EXPECT_GT(h.inter, 1e-3);  // the terms are not trivially zero
        EXPECT_GT(h.glr, 1e-3);
    }
}

TEST(Oga, BatchAverageAndZeroRule) {
    const int64_t c = 4;
    const std::vector<double> fa = features(3, c, 3), fb = features(3, c, 4);
    const std::vector<float> sa = {1, 2, 3}, sb = {2, 1, 3};
    const OgaOptions o;
    const OgaTerms one = oga_loss({objects(fa, c, kStudentBoxes, sa)}, {objects(fb, c, kTeacherBoxes, sb)}, o);
    // A second frame without proposals halves every term (DTS divides by the batch size).
    const OgaObjects none{Tensor::zeros({0, c}, DType::f64), {}, {}};
    const OgaTerms two = oga_loss({objects(fa, c, kStudentBoxes, sa), none}, {objects(fb, c, kTeacherBoxes, sb), none}, o);
    EXPECT_NEAR(two.loss.item(), one.loss.item() / 2, 1e-12);
    EXPECT_NEAR(two.inter_graph, one.inter_graph / 2, 1e-12);
    // Identical boxes on both sides: L_inter = 0, and DTS then returns 0 for the whole loss.
    const OgaTerms same = oga_loss({objects(fa, c, kTeacherBoxes, sa)}, {objects(fb, c, kTeacherBoxes, sb)}, o);
    EXPECT_EQ(same.matched, 3);
    EXPECT_EQ(same.loss.item(), 0.0);
}

TEST(Oga, GradcheckStudentFeatures) {
    const int64_t c = 4;
    const Tensor fb = Tensor::from_vector<double>(features(3, c, 6), {3, c});
    const std::vector<float> sa = {1.5f, -0.4f, 2.0f}, sb = {1.2f, 0.3f, 1.8f};
    for (bool reweight : {true, false}) {
        OgaOptions o;
        o.reweight = reweight;
        o.object_weight = 0.7;  // a visible object term
        gradcheck("oga_loss", [&](const std::vector<Tensor>& in) {
            return oga_loss({OgaObjects{in[0], kStudentBoxes, sa}}, {OgaObjects{fb, kTeacherBoxes, sb}}, o).loss;
        }, {Tensor::from_vector<double>(features(3, c, 5), {3, c})}, 1e-6, 1e-6);
    }
    // The teacher's side is a constant.
    Tensor fs = Tensor::from_vector<double>(features(3, c, 7), {3, c}), ft = fb.clone();
    fs.set_requires_grad(true);
    ft.set_requires_grad(true);
    lsf::backward(oga_loss({OgaObjects{fs, kStudentBoxes, sa}}, {OgaObjects{ft, kTeacherBoxes, sb}}, OgaOptions{}).loss);
    EXPECT_TRUE(fs.grad().defined());
    EXPECT_FALSE(ft.grad().defined());
}
