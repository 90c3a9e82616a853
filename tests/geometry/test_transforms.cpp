// Tests of lib/geometry/transforms.h: frame transforms against an independent Eigen oracle with
// a real KITTI calib (training/calib/000000.txt, numbers copied here), box round trips, the yaw
// convention through corners, points in boxes against brute force, image-box projection.
#include <gtest/gtest.h>
#include <omp.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "lib/geometry/transforms.h"

using namespace lsf;

namespace {

const double kPi = 3.14159265358979323846;

// KITTI training/calib/000000.txt (P2, R0_rect, Tr_velo_to_cam).
Calib real_calib() {
    Calib c;
    c.P2 = {7.070493e+02, 0, 6.040814e+02, 4.575831e+01, 0, 7.070493e+02, 1.805066e+02,
            -3.454157e-01, 0, 0, 1, 4.981016e-03};
    c.R0_rect = {9.999128e-01, 1.009263e-02, -8.511932e-03, -1.012729e-02, 9.999406e-01,
                 -4.037671e-03, 8.470675e-03, 4.123522e-03, 9.999556e-01};
    c.Tr_velo_to_cam = {6.927964e-03, -9.999722e-01, -2.757829e-03, -2.457729e-02,
                        -1.162982e-03, 2.749836e-03, -9.999955e-01, -6.127237e-02,
                        9.999753e-01, 6.931141e-03, -1.143899e-03, -3.321029e-01};
    return c;
}

// An exact axis permutation: camera x = -lidar y, y = -lidar z, z = lidar x.
Calib permutation_calib() {
    Calib c;
    c.P2 = {700, 0, 600, 0, 0, 700, 180, 0, 0, 0, 1, 0};
    c.R0_rect = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    c.Tr_velo_to_cam = {0, -1, 0, 0, 0, 0, -1, 0, 1, 0, 0, 0};
    return c;
}

Eigen::Matrix4d velo_to_rect_oracle(const Calib& c) {
    Eigen::Matrix4d R = Eigen::Matrix4d::Identity(), T = Eigen::Matrix4d::Identity();
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) R(r, k) = c.R0_rect[r * 3 + k];
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 4; ++k) T(r, k) = c.Tr_velo_to_cam[r * 4 + k];
    return R * T;
}

}  // namespace

TEST(Transforms, LidarToRectMatchesEigenOracle) {
    const Calib c = real_calib();
    const Eigen::Matrix4d M = velo_to_rect_oracle(c), Minv = M.inverse();
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(-50, 50);
    for (int t = 0; t < 100; ++t) {
        const Vec3 p = {u(rng), u(rng), u(rng) / 10};
        const Vec3 q = lidar_to_rect(p, c);
        const Eigen::Vector4d e = M * Eigen::Vector4d(p[0], p[1], p[2], 1);
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(q[k], e[k], 1e-9);
        const Vec3 back = rect_to_lidar(q, c);
        const Eigen::Vector4d eb = Minv * Eigen::Vector4d(q[0], q[1], q[2], 1);
        for (int k = 0; k < 3; ++k) {
            EXPECT_NEAR(back[k], p[k], 1e-9);
            EXPECT_NEAR(back[k], eb[k], 1e-9);
        }
    }
}

TEST(Transforms, RealLabelToLidarAndBack) {
    // training/label_2/000000.txt: Pedestrian, h w l = 1.89 0.48 1.20, x y z = 1.84 1.47 8.41, ry 0.01.
    const Calib c = real_calib();
    CameraBox cam{1.89, 0.48, 1.20, 1.84, 1.47, 8.41, 0.01};
    const Box3D b = camera_to_lidar(cam, c);
    // Hand check: LiDAR x ~ camera z + 0.27, y ~ -camera x, z ~ -camera y + h/2 - 0.08.
    EXPECT_NEAR(b.x, 8.41 + 0.33, 0.1);
    EXPECT_NEAR(b.y, -1.84, 0.1);
    EXPECT_NEAR(b.z, -1.47 + 1.89 / 2 - 0.06, 0.1);
    EXPECT_DOUBLE_EQ(b.l, 1.20);
    EXPECT_DOUBLE_EQ(b.w, 0.48);
    EXPECT_DOUBLE_EQ(b.h, 1.89);
    EXPECT_NEAR(b.yaw, -(0.01 + kPi / 2), 1e-15);
    const CameraBox r = lidar_to_camera(b, c);
    EXPECT_NEAR(r.x, cam.x, 1e-9);
    EXPECT_NEAR(r.y, cam.y, 1e-9);
    EXPECT_NEAR(r.z, cam.z, 1e-9);
    EXPECT_NEAR(r.ry, cam.ry, 1e-12);
    EXPECT_DOUBLE_EQ(r.h, cam.h);
    EXPECT_DOUBLE_EQ(r.w, cam.w);
    EXPECT_DOUBLE_EQ(r.l, cam.l);
}

TEST(Transforms, RandomBoxRoundTrip) {
    const Calib c = real_calib();
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0, 1);
    for (int t = 0; t < 200; ++t) {
        Box3D b{70 * u(rng), 80 * u(rng) - 40, 3 * u(rng) - 2, 1 + 4 * u(rng), 0.5 + 2 * u(rng),
                1 + u(rng), 2 * kPi * u(rng) - kPi};
        const Box3D r = camera_to_lidar(lidar_to_camera(b, c), c);
        EXPECT_NEAR(r.x, b.x, 1e-9);
        EXPECT_NEAR(r.y, b.y, 1e-9);
        EXPECT_NEAR(r.z, b.z, 1e-9);
        EXPECT_NEAR(r.yaw, b.yaw, 1e-12);
        EXPECT_DOUBLE_EQ(r.l, b.l);
    }
}

TEST(Transforms, CameraCornersMapToLidarCorners) {
    // With an exact axis permutation the camera corners, mapped to LiDAR, are the LiDAR corners
    // in the same order: this pins the yaw convention ry = -yaw - pi/2 and both corner orders.
    const Calib c = permutation_calib();
    for (double yaw : {0.0, 0.3, 1.7, -2.9, kPi}) {
        const Box3D b{10, -3, -0.7, 4.2, 1.8, 1.5, yaw};
        const Corners lc = box_corners(b);
        const Corners cc = camera_box_corners(lidar_to_camera(b, c));
        for (int k = 0; k < 8; ++k) {
            const Vec3 p = rect_to_lidar(cc[k], c);
            for (int d = 0; d < 3; ++d) EXPECT_NEAR(p[d], lc[k][d], 1e-9) << "corner " << k;
        }
    }
}

TEST(Transforms, BoxCornersHandValues) {
    const Corners cs = box_corners({1, 2, 3, 4, 2, 6, kPi / 2});
    // yaw = 90 deg: length along +y. Corner 0 = (+l/2, +w/2, -h/2) -> (1 - 1, 2 + 2, 0).
    EXPECT_NEAR(cs[0][0], 0, 1e-12);
    EXPECT_NEAR(cs[0][1], 4, 1e-12);
    EXPECT_NEAR(cs[0][2], 0, 1e-12);
    EXPECT_NEAR(cs[6][0], 2, 1e-12);  // (-l/2, -w/2, +h/2) -> (1 + 1, 2 - 2, 6)
    EXPECT_NEAR(cs[6][1], 0, 1e-12);
    EXPECT_NEAR(cs[6][2], 6, 1e-12);
}

TEST(Transforms, AlphaAndLimitPeriod) {
    // A car straight ahead (y = 0) facing +x: ry = -pi/2, alpha = -atan2(0, x) + ry = -pi/2.
    EXPECT_NEAR(observation_alpha({10, 0, 0, 4, 2, 1.5, 0}), -kPi / 2, 1e-12);
    // To the left (y = x): alpha = -atan2(-x, x) + ry = pi/4 - pi/2.
    EXPECT_NEAR(observation_alpha({10, 10, 0, 4, 2, 1.5, 0}), kPi / 4 - kPi / 2, 1e-12);
    EXPECT_NEAR(limit_period(3 * kPi / 2), -kPi / 2, 1e-12);
    EXPECT_NEAR(limit_period(-kPi), -kPi, 1e-12);
    EXPECT_NEAR(limit_period(kPi), -kPi, 1e-12);
    EXPECT_NEAR(limit_period(0.5, 0, kPi), 0.5, 1e-12);
    EXPECT_NEAR(limit_period(-0.5, 0, kPi), kPi - 0.5, 1e-12);
}

TEST(Transforms, RectToImageAndProjectedBox) {
    const Calib c = real_calib();
    const Vec3 uv = rect_to_image({1.0, 1.5, 10.0}, c);
    const double w = 10.0 + 4.981016e-03;
    EXPECT_NEAR(uv[0], (707.0493 * 1.0 + 604.0814 * 10 + 45.75831) / w, 1e-9);
    EXPECT_NEAR(uv[1], (707.0493 * 1.5 + 180.5066 * 10 - 0.3454157) / w, 1e-9);
    EXPECT_NEAR(uv[2], 10.0, 1e-12);
    // The projected box is the min/max over the 8 projected corners.
    const CameraBox cam{1.5, 1.6, 3.9, 2.0, 1.6, 15.0, 0.4};
    const auto box = project_to_image_box(cam, c);
    double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
    for (const Vec3& p : camera_box_corners(cam)) {
        const Vec3 q = rect_to_image(p, c);
        x0 = std::min(x0, q[0]), y0 = std::min(y0, q[1]);
        x1 = std::max(x1, q[0]), y1 = std::max(y1, q[1]);
    }
    EXPECT_DOUBLE_EQ(box[0], x0);
    EXPECT_DOUBLE_EQ(box[3], y1);
    EXPECT_GT(box[2] - box[0], 50);
    // Clipping to the image: a box near the right edge.
    const CameraBox edge{1.5, 1.6, 3.9, 8.0, 1.6, 10.0, 0.0};
    const auto raw = project_to_image_box(edge, c), clip = project_to_image_box(edge, c, 1242, 375);
    EXPECT_GT(raw[2], 1241);
    EXPECT_DOUBLE_EQ(clip[2], 1241);
    EXPECT_DOUBLE_EQ(clip[0], raw[0]);
}

TEST(Transforms, PointInBoxBoundaries) {
    const Box3D b{0, 0, 0, 4, 2, 2, 0};
    EXPECT_TRUE(point_in_box(b, 0, 0, 0));
    EXPECT_TRUE(point_in_box(b, 1.99, 0.99, 1.0));    // z boundary inclusive
    EXPECT_FALSE(point_in_box(b, 2.0, 0, 0));         // x boundary strict
    EXPECT_FALSE(point_in_box(b, 0, 1.0, 0));         // y boundary strict
    EXPECT_FALSE(point_in_box(b, 0, 0, 1.0001));
    const Box3D r{5, 5, 0, 4, 2, 2, kPi / 2};          // length along y
    EXPECT_TRUE(point_in_box(r, 5, 6.9, 0));
    EXPECT_FALSE(point_in_box(r, 6.9, 5, 0));
}

TEST(Transforms, PointsInBoxesMatchesBruteForceAndThreads) {
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(-20, 20);
    std::vector<float> pts;
    for (int i = 0; i < 20000; ++i) {
        pts.push_back(u(rng));
        pts.push_back(u(rng));
        pts.push_back(u(rng) / 10);
        pts.push_back(0.5f);  // reflectance: stride 4
    }
    std::vector<Box3D> boxes;
    std::uniform_real_distribution<double> v(0, 1);
    for (int j = 0; j < 30; ++j)
        boxes.push_back({40 * v(rng) - 20, 40 * v(rng) - 20, 0, 1 + 5 * v(rng), 1 + 2 * v(rng),
                         1 + v(rng), 6 * v(rng)});
    omp_set_num_threads(1);
    const auto one = points_in_boxes(pts.data(), 20000, 4, boxes);
    omp_set_num_threads(2);
    const auto two = points_in_boxes(pts.data(), 20000, 4, boxes);
    EXPECT_EQ(one, two);
    int inside = 0;
    for (int i = 0; i < 20000; ++i) {
        int ref = -1;
        for (size_t j = 0; j < boxes.size() && ref < 0; ++j)
            if (point_in_box(boxes[j], pts[4 * i], pts[4 * i + 1], pts[4 * i + 2])) ref = int(j);
        ASSERT_EQ(one[i], ref) << "point " << i;
        inside += ref >= 0;
    }
    EXPECT_GT(inside, 100);
}
