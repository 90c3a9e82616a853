// Global augmentations (flip, rotation, scaling; replayable records) and random object scaling:
// points and boxes move together, hand-computed transforms, and the teacher/student replay.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "lib/augment/global.h"
#include "lib/augment/object_scaling.h"
#include "lib/geometry/iou.h"
#include "tests/augment/aug_test_util.h"

using namespace lsf;
using namespace lsf::augment;
using testing_util::make_scene;
using testing_util::owners_by_id;

TEST(GlobalAug, HandComputedTransform) {
    AugFrame f;
    f.points.dim = 4;
    f.points.data = {1, 2, 3, 0.5f};
    f.boxes = {Box3D{1, 2, 3, 4, 2, 1.5, 0.3}};
    f.names = {"Car"};
    GlobalParams p;
    p.flip_x = true;
    p.rotation = M_PI / 2;
    p.scale = 2;
    apply_global(p, &f);
    // flip x: (1, -2, 3); rotate +90 deg: (2, 1, 3); scale 2: (4, 2, 6).
    EXPECT_NEAR(f.points.data[0], 4, 1e-6);
    EXPECT_NEAR(f.points.data[1], 2, 1e-6);
    EXPECT_NEAR(f.points.data[2], 6, 1e-6);
    EXPECT_EQ(f.points.data[3], 0.5f);
    EXPECT_NEAR(f.boxes[0].x, 4, 1e-12);
    EXPECT_NEAR(f.boxes[0].y, 2, 1e-12);
    EXPECT_NEAR(f.boxes[0].z, 6, 1e-12);
    EXPECT_NEAR(f.boxes[0].l, 8, 1e-12);
    EXPECT_NEAR(f.boxes[0].yaw, -0.3 + M_PI / 2, 1e-12);
    // flip y: x -> -x, heading -> -(heading + pi), wrapped into [-pi, pi).
    GlobalParams q;
    q.flip_y = true;
    std::vector<Box3D> b = {Box3D{5, 1, 0, 4, 2, 1.5, 0.3}};
    apply_global(q, &b);
    EXPECT_NEAR(b[0].x, -5, 1e-12);
    EXPECT_NEAR(b[0].yaw, M_PI - 0.3, 1e-12);
}

TEST(GlobalAug, PointsAndBoxesMoveTogether) {
    GlobalAugConfig cfg;
    cfg.flip_y = true;
    for (uint64_t seed = 0; seed < 8; ++seed) {
        AugFrame f = make_scene(seed);
        std::vector<int> before = owners_by_id(f);
        Rng rng(seed);
        GlobalParams p = draw_global(cfg, rng);
        EXPECT_GE(p.rotation, cfg.rotation[0]);
        EXPECT_LE(p.rotation, cfg.rotation[1]);
        EXPECT_GE(p.scale, 0.95);
        EXPECT_LE(p.scale, 1.05);
        apply_global(p, &f);
        EXPECT_EQ(owners_by_id(f), before);
        for (const Box3D& b : f.boxes) {
            EXPECT_GE(b.yaw, -M_PI);
            EXPECT_LT(b.yaw, M_PI);
        }
    }
}

TEST(GlobalAug, ReplayGivesTeacherAndStudentTheSameTransform) {
    AugFrame teacher = make_scene(3);
    AugFrame student = teacher;  // a sparser view: every 3rd point
    std::vector<uint8_t> keep(size_t(student.points.size()));
    for (size_t i = 0; i < keep.size(); ++i) keep[i] = i % 3 == 0;
    filter_points(&student.points, keep);
    Rng rng(11);
    GlobalAugConfig cfg;
    cfg.flip_y = true;
    GlobalParams p = draw_global(cfg, rng);
    apply_global(p, &teacher);
    apply_global(p, &student);
    for (int64_t i = 0; i < student.points.size(); ++i)
        ASSERT_EQ(std::memcmp(student.points.point(i), teacher.points.point(i * 3), 5 * sizeof(float)), 0);
    ASSERT_EQ(student.boxes.size(), teacher.boxes.size());
    for (size_t j = 0; j < teacher.boxes.size(); ++j) {
        EXPECT_EQ(student.boxes[j].x, teacher.boxes[j].x);
        EXPECT_EQ(student.boxes[j].yaw, teacher.boxes[j].yaw);
    }
    // The same seed draws the same record; another seed another one.
    Rng r1(11), r2(11), r3(12);
    GlobalParams a = draw_global(cfg, r1), b = draw_global(cfg, r2), c = draw_global(cfg, r3);
    EXPECT_EQ(a.rotation, b.rotation);
    EXPECT_EQ(a.scale, b.scale);
    EXPECT_NE(a.rotation, c.rotation);
}

TEST(ObjectScaling, ScalesObjectsWithTheirPointsOnTheGround) {
    int64_t total_removed = 0;
    for (uint64_t seed = 0; seed < 6; ++seed) {
        AugFrame f = make_scene(seed);
        // Background points right next to box 0 that a grown box would swallow.
        Box3D b0 = f.boxes[0];
        for (int k = 0; k < 20; ++k) {
            double lx = b0.l / 2 + 0.05, ly = -0.4 + 0.04 * k;
            f.points.data.insert(f.points.data.end(), {float(b0.x + lx * std::cos(b0.yaw) - ly * std::sin(b0.yaw)),
                                                       float(b0.y + lx * std::sin(b0.yaw) + ly * std::cos(b0.yaw)),
                                                       float(b0.z), 0.1f, float(f.points.size())});
            f.points.ring.push_back(0);
        }
        AugFrame before = f;
        std::vector<int> own = owners_by_id(f);
        ObjectScalingConfig cfg;
        cfg.range = {0.8, 1.2};
        Rng rng(seed);
        int n = random_object_scaling(cfg, rng, &f);
        EXPECT_EQ(n, int(f.boxes.size()));  // the grid leaves room for every box
        for (size_t j = 0; j < f.boxes.size(); ++j) {
            const Box3D &a = before.boxes[j], &b = f.boxes[j];
            double s = b.l / a.l;
            EXPECT_GE(s, 0.8);
            EXPECT_LE(s, 1.2);
            EXPECT_NEAR(b.w / a.w, s, 1e-12);
            EXPECT_NEAR(b.h / a.h, s, 1e-12);
            EXPECT_NEAR(b.z - b.h / 2, a.z - a.h / 2, 1e-12);  // bottom stays on the ground
            for (size_t k = 0; k < j; ++k) EXPECT_EQ(iou_bev(b, f.boxes[k]), 0.0);
        }
        std::vector<int> after = owners_by_id(f, own.size());
        int64_t removed = 0;
        for (size_t id = 0; id < own.size(); ++id) {
            bool exists = false;
            for (int64_t i = 0; i < f.points.size() && !exists; ++i) exists = size_t(f.points.point(i)[4]) == id;
            if (own[id] >= 0) {
                EXPECT_TRUE(exists) << "object point " << id << " lost";
                EXPECT_EQ(after[id], own[id]) << "object point " << id << " left its box";
            } else if (!exists) {
                ++removed;
            }
        }
        EXPECT_EQ(int64_t(before.points.size()) - f.points.size(), removed);
        total_removed += removed;
        EXPECT_EQ(f.points.ring.size(), size_t(f.points.size()));
        // Background points inside a grown box were removed.
        for (int64_t i = 0; i < f.points.size(); ++i) {
            int id = int(f.points.point(i)[4]);
            if (own[size_t(id)] < 0) {
                EXPECT_EQ(after[size_t(id)], -1);
            }
        }
    }
    EXPECT_GT(total_removed, 0);  // some box grew over the background points next to it
}
