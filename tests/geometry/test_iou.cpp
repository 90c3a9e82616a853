// Tests of lib/geometry/iou.h: rotated BEV / 3D IoU against Monte-Carlo estimates and
// hand-computed values (octagon, half-overlapping cubes), symmetry, yaw periodicity, identical,
// disjoint and touching boxes, degenerate sizes, the axis-aligned fast path, the nearest-BEV IoU
// and thread-count independence of the matrices.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <random>

#include "lib/geometry/iou.h"
#include "lib/geometry/transforms.h"

using namespace lsf;

namespace {
const double kPi = 3.14159265358979323846;

// Monte-Carlo IoU over the bounding square of both boxes, with n samples (seeded).
double mc_iou_3d(const Box3D& a, const Box3D& b, int n, uint32_t seed) {
    const double ra = std::hypot(a.l, a.w) / 2, rb = std::hypot(b.l, b.w) / 2;
    const double x0 = std::min(a.x - ra, b.x - rb), x1 = std::max(a.x + ra, b.x + rb);
    const double y0 = std::min(a.y - ra, b.y - rb), y1 = std::max(a.y + ra, b.y + rb);
    const double z0 = std::min(a.z - a.h / 2, b.z - b.h / 2), z1 = std::max(a.z + a.h / 2, b.z + b.h / 2);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> ux(x0, x1), uy(y0, y1), uz(z0, z1);
    long in_a = 0, in_b = 0, both = 0;
    for (int i = 0; i < n; ++i) {
        const double x = ux(rng), y = uy(rng), z = uz(rng);
        const bool pa = point_in_box(a, x, y, z), pb = point_in_box(b, x, y, z);
        in_a += pa, in_b += pb, both += pa && pb;
    }
    return double(both) / double(in_a + in_b - both);
}

Box3D random_box(std::mt19937& rng) {
    std::uniform_real_distribution<double> u(0, 1);
    return {3 * u(rng), 3 * u(rng), u(rng), 1 + 4 * u(rng), 0.5 + 2 * u(rng), 0.5 + 2 * u(rng),
            2 * kPi * u(rng) - kPi};
}
}  // namespace

TEST(Iou, MatchesMonteCarlo) {
    std::mt19937 rng(11);
    int overlapping = 0;
    for (int t = 0; t < 40; ++t) {
        const Box3D a = random_box(rng), b = random_box(rng);
        const double exact = iou_3d(a, b);
        const double mc = mc_iou_3d(a, b, 200000, 100 + t);
        // Binomial noise of the estimate is well below 0.01 at 2e5 samples for these sizes.
        EXPECT_NEAR(exact, mc, 0.01) << "pair " << t;
        overlapping += exact > 0.05;
    }
    EXPECT_GT(overlapping, 10);
}

TEST(Iou, HandComputedValues) {
    // Unit cubes offset by 0.5 in x: inter 0.5, union 1.5.
    EXPECT_NEAR(iou_3d({0, 0, 0, 1, 1, 1, 0}, {0.5, 0, 0, 1, 1, 1, 0}), 1.0 / 3, 1e-12);
    // Also with a vertical offset 0.5: inter 0.25, union 1.75.
    EXPECT_NEAR(iou_3d({0, 0, 0, 1, 1, 1, 0}, {0.5, 0, 0.5, 1, 1, 1, 0}), 0.25 / 1.75, 1e-12);
    // Unit square and the same square rotated 45 deg: a regular octagon of area 2(sqrt2 - 1).
    const double oct = 2 * (std::sqrt(2.0) - 1);
    EXPECT_NEAR(iou_bev({0, 0, 0, 1, 1, 1, 0}, {0, 0, 0, 1, 1, 1, kPi / 4}), oct / (2 - oct), 1e-12);
    // Crossed 4x1 rectangles: inter 1, union 7.
    EXPECT_NEAR(iou_bev({0, 0, 0, 4, 1, 1, 0.0}, {0, 0, 0, 4, 1, 1, kPi / 2 + 1e-7}), 1.0 / 7, 1e-6);
}

TEST(Iou, SymmetryAndPeriodicity) {
    std::mt19937 rng(5);
    for (int t = 0; t < 200; ++t) {
        Box3D a = random_box(rng), b = random_box(rng);
        const double v = iou_3d(a, b);
        EXPECT_NEAR(v, iou_3d(b, a), 1e-12);
        EXPECT_NEAR(iou_bev(a, b), iou_bev(b, a), 1e-12);
        Box3D a2 = a;
        a2.yaw += kPi;  // a box is symmetric under a half turn
        EXPECT_NEAR(iou_3d(a2, b), v, 1e-9);
        a2.yaw += 3 * kPi;
        EXPECT_NEAR(iou_3d(a2, b), v, 1e-9);
        EXPECT_GE(v, 0);
        EXPECT_LE(v, 1 + 1e-12);
    }
}

TEST(Iou, IdenticalDisjointTouchingDegenerate) {
    const Box3D a{1, 2, 0.5, 4, 2, 1.5, 0.7};
    EXPECT_NEAR(iou_3d(a, a), 1.0, 1e-12);
    EXPECT_NEAR(iou_bev(a, a), 1.0, 1e-12);
    EXPECT_EQ(iou_3d(a, {50, 2, 0.5, 4, 2, 1.5, 0.7}), 0.0);
    // Same footprint, stacked vertically: BEV 1, 3D 0 (touching faces).
    const Box3D up{1, 2, 2.0, 4, 2, 1.5, 0.7};
    EXPECT_NEAR(iou_bev(a, up), 1.0, 1e-12);
    EXPECT_EQ(iou_3d(a, up), 0.0);
    // Touching edges in BEV, axis-aligned and rotated.
    EXPECT_EQ(iou_bev({0, 0, 0, 2, 2, 1, 0}, {2, 0, 0, 2, 2, 1, 0}), 0.0);
    const double c = std::cos(0.3), s = std::sin(0.3);
    EXPECT_NEAR(iou_bev({0, 0, 0, 2, 2, 1, 0.3}, {2 * c, 2 * s, 0, 2, 2, 1, 0.3}), 0.0, 1e-12);
    // Degenerate sizes.
    EXPECT_EQ(iou_3d({0, 0, 0, 0, 2, 1, 0}, {0, 0, 0, 4, 2, 1, 0}), 0.0);
    EXPECT_EQ(iou_3d({0, 0, 0, 4, 2, 0, 0}, {0, 0, 0, 4, 2, 0, 0}), 0.0);
    EXPECT_EQ(iou_bev({0, 0, 0, 0, 0, 0, 0}, {0, 0, 0, 0, 0, 0, 0}), 0.0);
    // Contained box: IoU = small area / big area.
    EXPECT_NEAR(iou_bev({0, 0, 0, 4, 4, 1, 0.2}, {0.1, 0, 0, 1, 1, 1, 1.1}), 1.0 / 16, 1e-12);
}

TEST(Iou, AxisAlignedFastPathEqualsClipping) {
    std::mt19937 rng(9);
    for (int t = 0; t < 200; ++t) {
        Box3D a = random_box(rng), b = random_box(rng);
        a.yaw = (t % 4) * kPi / 2;  // fast path
        b.yaw = ((t / 4) % 4) * kPi / 2 - kPi;
        Box3D a2 = a, b2 = b;
        a2.yaw += 1e-9;  // generic clipping
        b2.yaw -= 1e-9;
        EXPECT_NEAR(iou_bev(a, b), iou_bev(a2, b2), 1e-7);
    }
}

TEST(Iou, NearestBevSwapsAtQuarterTurn) {
    const Box3D a{0, 0, 0, 4, 2, 1, 0};
    // Rotated by 80 deg -> treated as rotated by 90: footprint 2 x 4, overlap 2x2 = 4, union 12.
    EXPECT_NEAR(iou_bev_nearest(a, {0, 0, 0, 4, 2, 1, 80 * kPi / 180}), 4.0 / 12, 1e-12);
    EXPECT_NEAR(iou_bev_nearest(a, {0, 0, 0, 4, 2, 1, 40 * kPi / 180}), 1.0, 1e-12);
    EXPECT_NEAR(iou_bev_nearest(a, {0, 0, 0, 4, 2, 1, kPi}), 1.0, 1e-12);
}

TEST(Iou, MatrixMatchesPairsAndThreads) {
    std::mt19937 rng(13);
    std::vector<Box3D> a, b;
    for (int i = 0; i < 57; ++i) a.push_back(random_box(rng));
    for (int i = 0; i < 31; ++i) b.push_back(random_box(rng));
    for (IouKind k : {IouKind::kBev, IouKind::k3d, IouKind::kBevNearest}) {
        omp_set_num_threads(1);
        const auto m1 = iou_matrix(a, b, k);
        omp_set_num_threads(2);
        const auto m2 = iou_matrix(a, b, k);
        ASSERT_EQ(m1, m2);
        for (size_t i = 0; i < a.size(); ++i)
            for (size_t j = 0; j < b.size(); ++j) {
                const double ref = k == IouKind::kBev ? iou_bev(a[i], b[j])
                                   : k == IouKind::k3d ? iou_3d(a[i], b[j])
                                                       : iou_bev_nearest(a[i], b[j]);
                ASSERT_EQ(m1[i * b.size() + j], ref);
            }
    }
}
