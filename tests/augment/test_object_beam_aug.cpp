// The object-level baselines' kernels and the beam re-sampling options: SN (normalize_object_size)
// against the box-frame formula, object rotation against a hand rotation about the box centre,
// the class filter, PA-AUG's string form read as pa-aug's interpret_pa_aug_param reads it, and
// DTS's FILTER_GT_BOXES / per-pair BEAM_PROB.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "lib/augment/beam_resample.h"
#include "lib/augment/object_rotation.h"
#include "lib/augment/object_scaling.h"
#include "lib/augment/part_aware.h"
#include "lib/core/check.h"
#include "lib/geometry/iou.h"
#include "tests/augment/aug_test_util.h"

using namespace lsf;
using namespace lsf::augment;
using testing_util::make_scene;
using testing_util::owners_by_id;

namespace {

// (u, v, z - bottom) of a point in box b's frame.
std::array<double, 3> local(const Box3D& b, const float* p) {
    const double c = std::cos(b.yaw), s = std::sin(b.yaw), dx = p[0] - b.x, dy = p[1] - b.y;
    return {dx * c + dy * s, -dx * s + dy * c, p[2] - (b.z - b.h / 2)};
}

const float* point_by_id(const AugFrame& f, int id) {
    for (int64_t i = 0; i < f.points.size(); ++i)
        if (int(f.points.point(i)[4]) == id) return f.points.point(i);
    return nullptr;
}

}  // namespace

TEST(ObjectSize, ResizesSelectedBoxesAndTheirPointsAboutTheBottomCentre) {
    AugFrame f = make_scene(3), before = f;
    const std::vector<int> own = owners_by_id(f);
    ObjectSizeConfig cfg;
    cfg.size_res = {-0.91, -0.49, -0.26};
    cfg.classes = {"Car"};
    EXPECT_EQ(normalize_object_size(cfg, &f), 5);  // 5 cars, the pedestrian (box 5) is not selected
    ASSERT_EQ(f.boxes.size(), before.boxes.size());
    EXPECT_EQ(f.points.size(), before.points.size());  // shrinking removes nothing
    for (size_t j = 0; j < f.boxes.size(); ++j) {
        const Box3D &a = before.boxes[j], &b = f.boxes[j];
        const bool car = j != 5;
        EXPECT_NEAR(b.l, a.l + (car ? -0.91 : 0), 1e-12);
        EXPECT_NEAR(b.w, a.w + (car ? -0.49 : 0), 1e-12);
        EXPECT_NEAR(b.h, a.h + (car ? -0.26 : 0), 1e-12);
        EXPECT_NEAR(b.z - b.h / 2, a.z - a.h / 2, 1e-12);  // on the ground
        EXPECT_EQ(b.x, a.x);
        EXPECT_EQ(b.yaw, a.yaw);
    }
    int checked = 0;
    for (size_t id = 0; id < own.size(); ++id) {
        const float* p0 = point_by_id(before, int(id));
        const float* p1 = point_by_id(f, int(id));
        ASSERT_NE(p1, nullptr);
        if (own[id] < 0 || own[id] == 5) {  // background and the pedestrian: untouched
            EXPECT_EQ(p0[0], p1[0]);
            EXPECT_EQ(p0[2], p1[2]);
            continue;
        }
        const Box3D &a = before.boxes[size_t(own[id])], &b = f.boxes[size_t(own[id])];
        const auto u0 = local(a, p0), u1 = local(b, p1);
        EXPECT_NEAR(u1[0], u0[0] * b.l / a.l, 2e-5);
        EXPECT_NEAR(u1[1], u0[1] * b.w / a.w, 2e-5);
        EXPECT_NEAR(u1[2], u0[2] * b.h / a.h, 2e-5);
        EXPECT_TRUE(point_in_box(b, p1[0], p1[1], p1[2]));
        ++checked;
    }
    EXPECT_EQ(checked, 5 * 200);
}

TEST(ObjectSize, GrowingRemovesCoveredPointsAndNonPositiveSizesDropTheBox) {
    AugFrame f = make_scene(4);
    // Background points just outside box 0's side: a box 0.6 m wider covers them.
    const Box3D b0 = f.boxes[0];
    for (int k = 0; k < 10; ++k) {
        const double lx = -1.0 + 0.2 * k, ly = b0.w / 2 + 0.1;
        f.points.data.insert(f.points.data.end(), {float(b0.x + lx * std::cos(b0.yaw) - ly * std::sin(b0.yaw)),
                                                   float(b0.y + lx * std::sin(b0.yaw) + ly * std::cos(b0.yaw)),
                                                   float(b0.z), 0.f, float(f.points.size())});
        f.points.ring.push_back(0);
    }
    const int64_t n = f.points.size();
    ObjectSizeConfig grow;
    grow.size_res = {0.0, 0.6, 0.0};
    grow.classes = {"Car"};
    EXPECT_EQ(normalize_object_size(grow, &f), 5);
    EXPECT_EQ(f.points.size(), n - 10);
    EXPECT_EQ(f.points.ring.size(), size_t(f.points.size()));
    for (int k = 0; k < 10; ++k) EXPECT_EQ(point_by_id(f, int(n - 10 + k)), nullptr);

    AugFrame g = make_scene(4);
    const int64_t m = g.points.size();
    ObjectSizeConfig too_small;
    too_small.size_res = {-5.0, 0.0, 0.0};  // l 4.2 - 5 < 0
    too_small.classes = {"Car"};
    EXPECT_EQ(normalize_object_size(too_small, &g), 0);
    ASSERT_EQ(g.boxes.size(), 1u);  // the 5 cars are removed from the GT, the pedestrian stays
    EXPECT_EQ(g.names[0], "Pedestrian");
    EXPECT_EQ(g.points.size(), m);  // the points stay
}

TEST(ObjectRotation, TurnsBoxesWithTheirPointsAboutTheCentre) {
    for (uint64_t seed = 0; seed < 4; ++seed) {
        AugFrame f = make_scene(seed), before = f;
        const std::vector<int> own = owners_by_id(f);
        ObjectRotationConfig cfg;
        cfg.prob = 1.0;
        cfg.range = {-0.5, 0.5};
        cfg.classes = {"Car"};
        Rng rng(seed);
        EXPECT_EQ(random_object_rotation(cfg, rng, &f), 5);  // the grid leaves room to turn every car
        for (size_t j = 0; j < f.boxes.size(); ++j) {
            const Box3D &a = before.boxes[j], &b = f.boxes[j];
            const double r = limit_period(b.yaw - a.yaw, 0.5, 2 * M_PI);
            if (j == 5)
                EXPECT_EQ(r, 0.0);
            else
                EXPECT_TRUE(std::fabs(r) <= 0.5 && r != 0.0) << r;
            EXPECT_EQ(b.x, a.x);
            EXPECT_EQ(b.l, a.l);
            for (size_t k = 0; k < j; ++k) EXPECT_EQ(iou_bev(b, f.boxes[k]), 0.0);
        }
        for (size_t id = 0; id < own.size(); ++id) {
            const float* p0 = point_by_id(before, int(id));
            const float* p1 = point_by_id(f, int(id));
            if (own[id] < 0) continue;  // background: untouched or removed
            ASSERT_NE(p1, nullptr);
            const Box3D &a = before.boxes[size_t(own[id])], &b = f.boxes[size_t(own[id])];
            const double r = b.yaw - a.yaw, dx = p0[0] - a.x, dy = p0[1] - a.y;
            EXPECT_NEAR(p1[0], a.x + dx * std::cos(r) - dy * std::sin(r), 2e-5);
            EXPECT_NEAR(p1[1], a.y + dx * std::sin(r) + dy * std::cos(r), 2e-5);
            EXPECT_EQ(p1[2], p0[2]);
            EXPECT_TRUE(point_in_box(b, p1[0], p1[1], p1[2]));
        }
        // Remaining background points are outside every turned box.
        const std::vector<int> after = owners_by_id(f, own.size());
        for (size_t id = 0; id < own.size(); ++id)
            if (own[id] < 0 && point_by_id(f, int(id))) {
                EXPECT_EQ(after[id], -1);
            }
    }
    AugFrame f = make_scene(1), before = f;
    ObjectRotationConfig off;
    off.prob = 0.0;
    Rng rng(1);
    EXPECT_EQ(random_object_rotation(off, rng, &f), 0);
    EXPECT_EQ(f.points.data, before.points.data);
}

TEST(ObjectScaling, OnlySelectedClassesAreScaled) {
    AugFrame f = make_scene(2), before = f;
    ObjectScalingConfig cfg;
    cfg.range = {0.8, 0.9};
    cfg.classes = {"Pedestrian"};
    Rng rng(2);
    EXPECT_EQ(random_object_scaling(cfg, rng, &f), 1);
    for (size_t j = 0; j < 5; ++j) EXPECT_EQ(f.boxes[j].l, before.boxes[j].l);
    EXPECT_LT(f.boxes[5].l, before.boxes[5].l);
}

TEST(PartAware, StringFormAsPaAugReadsIt) {
    PartAwareConfig c = part_aware_config_from_string("dropout_p02_swap_p02_mix_p02_sparse40_p01_noise10_p01");
    EXPECT_EQ(c.dropout_parts, 1);
    EXPECT_DOUBLE_EQ(c.dropout_p, 0.2);
    EXPECT_DOUBLE_EQ(c.swap_p, 0.2);
    EXPECT_DOUBLE_EQ(c.mix_p, 0.2);
    EXPECT_EQ(c.sparse_points, 40);
    EXPECT_DOUBLE_EQ(c.sparse_p, 0.1);
    EXPECT_EQ(c.noise_points, 10);
    EXPECT_DOUBLE_EQ(c.noise_p, 0.1);
    EXPECT_EQ(c.jitter_p, 0.0);
    EXPECT_EQ(c.max_x, 100.0);
    PartAwareConfig d = part_aware_config_from_string("dropout3_p005_jitter05_distance40");
    EXPECT_EQ(d.dropout_parts, 3);
    EXPECT_DOUBLE_EQ(d.dropout_p, 0.05);
    EXPECT_DOUBLE_EQ(d.jitter_sigma, 0.5);  // 5 / 10^(2-1)
    EXPECT_DOUBLE_EQ(d.jitter_p, 1.0);      // no pXY: p 1
    EXPECT_EQ(d.max_x, 40.0);
    EXPECT_EQ(d.swap_p + d.mix_p + d.sparse_p + d.noise_p, 0.0);  // not named: off
    for (const char* bad : {"dropout_p5", "random_dropout", "swap2_p02", "dropout_dropout", "foo10", "dropout_p12",
                            "dropout__p02", "sparse4x"})
        EXPECT_THROW(part_aware_config_from_string(bad), Error) << bad;
}

namespace {
AugFrame ring_frame(int beams, int per_beam) {
    AugFrame f;
    f.points.dim = 5;
    for (int b = 0; b < beams; ++b)
        for (int k = 0; k < per_beam; ++k) {
            const double el = (2.0 - b * 26.0 / (beams - 1)) * M_PI / 180, az = -0.6 + 1.2 * k / per_beam, r = 15;
            f.points.data.insert(f.points.data.end(),
                                 {float(r * std::cos(el) * std::cos(az)), float(r * std::cos(el) * std::sin(az)),
                                  float(r * std::sin(el)), 0.5f, float(f.points.size())});
            f.points.ring.push_back(uint8_t(b));
        }
    // Box 0 holds points of beams 8..10 only, box 1 of many beams.
    // Box 0 holds points of beams 8..10 only (32 beams: 0.84 deg apart, z -1.23 / -1.45 / -1.67 at 15 m),
    // box 1 of many beams.
    f.boxes = {Box3D{14.93, 0, -1.45, 2, 3, 0.5, 0}, Box3D{12, 6, -1, 8, 6, 8, 0}};
    f.names = {"Car", "Car"};
    return f;
}
}  // namespace

TEST(BeamResample, FilterGtBoxesDropsBoxesLeftWithFewPoints) {
    for (uint64_t seed = 0; seed < 12; ++seed) {
        AugFrame f = ring_frame(32, 200), kept_all = f;
        const std::vector<int> before =
            count_points_in_boxes(f.points.data.data(), size_t(f.points.size()), 5, f.boxes);
        ASSERT_GT(before[0], 0);
        BeamDownsampleConfig cfg;
        cfg.keep_prob.assign(32, 0.5);
        cfg.min_points_of_gt = 20;
        Rng a(seed), b(seed);
        random_beam_downsample(cfg, a, &f);
        cfg.min_points_of_gt = 0;
        random_beam_downsample(cfg, b, &kept_all);
        EXPECT_EQ(f.points.data, kept_all.points.data);  // the same beams (same draws)
        const std::vector<int> n =
            count_points_in_boxes(kept_all.points.data.data(), size_t(kept_all.points.size()), 5, kept_all.boxes);
        std::vector<Box3D> want;
        for (size_t j = 0; j < n.size(); ++j)
            if (n[j] >= 20) want.push_back(kept_all.boxes[j]);
        ASSERT_EQ(f.boxes.size(), want.size());
        ASSERT_EQ(f.names.size(), want.size());
        for (size_t j = 0; j < want.size(); ++j) EXPECT_EQ(f.boxes[j].x, want[j].x);
    }
}

TEST(BeamResample, UpsamplePairProbabilitiesPickThePairs) {
    AugFrame f = ring_frame(8, 100);
    BeamUpsampleConfig cfg;
    cfg.max_dphi = 0.05;
    cfg.pair_prob = {0, 0, 1, 0, 0, 0, 0, 0};  // only beams 2 and 3
    Rng rng(5);
    EXPECT_EQ(random_beam_upsample(cfg, rng, &f), 100);
    for (size_t i = 800; i < f.points.ring.size(); ++i) EXPECT_EQ(f.points.ring[i], 2);
    AugFrame g = ring_frame(8, 100);
    cfg.pair_prob = {1, 1};  // fewer pairs than the cloud has
    EXPECT_THROW(random_beam_upsample(cfg, rng, &g), Error);
}
