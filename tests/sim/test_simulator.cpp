// Simulator tests (docs/simulator.md): determinism across runs and thread counts, the sensor model
// (beam count, elevations, azimuth grid, points per beam, dropout), points inside their boxes,
// label geometry (label FOV, dummy 2-D boxes, camera round trip) and the ray-caster analytics.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <unistd.h>
#include <map>
#include <set>

#include "lib/beams/beams.h"
#include "lib/geometry/transforms.h"
#include "lib/io/io_util.h"
#include "lib/io/kitti_dataset.h"
#include "lib/sim/raycast.h"
#include "lib/sim/simulator.h"
#include "tests/sim/sim_test_profiles.h"

#ifdef _OPENMP
#include <omp.h>
#endif

using namespace lsf;
using namespace lsf::sim;

namespace {
constexpr double kPi = 3.14159265358979323846;

void set_threads(int n) {
#ifdef _OPENMP
    omp_set_num_threads(n);
#else
    (void)n;
#endif
}

bool same_frame(const SimFrame& a, const SimFrame& b) {
    if (a.points.data.size() != b.points.data.size() || a.points.ring != b.points.ring) return false;
    if (std::memcmp(a.points.data.data(), b.points.data.data(), a.points.data.size() * sizeof(float)) != 0)
        return false;
    if (a.labels.size() != b.labels.size()) return false;
    for (size_t i = 0; i < a.labels.size(); ++i) {
        const KittiObject &x = a.labels[i], &y = b.labels[i];
        if (x.type != y.type || x.truncated != y.truncated || x.occluded != y.occluded || x.bbox != y.bbox ||
            x.box.x != y.box.x || x.box.z != y.box.z || x.box.ry != y.box.ry || x.box.l != y.box.l)
            return false;
    }
    return true;
}
}  // namespace

TEST(Simulator, SameSeedSameBytesOnAnyThreadCount) {
    SimProfile p = profiles::kitti_like();
    set_threads(1);
    SimFrame a = simulate_frame(p, 7, 3);
    set_threads(2);
    SimFrame b = simulate_frame(p, 7, 3);
    set_threads(4);  // more threads than cores: a different beam-to-thread schedule
    SimFrame c = simulate_frame(p, 7, 3);
    EXPECT_GT(a.points.size(), 50000);
    EXPECT_TRUE(same_frame(a, b));
    EXPECT_TRUE(same_frame(a, c));
    SimFrame d = simulate_frame(p, 8, 3), e = simulate_frame(p, 7, 4);
    EXPECT_FALSE(same_frame(a, d));
    EXPECT_FALSE(same_frame(a, e));
}

TEST(Simulator, BeamsElevationsAndPointsPerBeamMatchProfile) {
    for (SimProfile p : {profiles::exact(profiles::kitti_like()), profiles::exact(profiles::waymo_like())}) {
        SimFrame f = simulate_frame(p, 11, 0);
        std::vector<double> elev = beam_elevations(p.sensor);
        ASSERT_EQ(int(elev.size()), p.sensor.beams);
        EXPECT_NEAR(elev.front() * 180 / kPi, p.sensor.elevation_max_deg, 1e-9);
        EXPECT_NEAR(elev.back() * 180 / kPi, p.sensor.elevation_min_deg, 1e-9);
        std::vector<int> per_beam(size_t(p.sensor.beams), 0);
        double step = 2 * kPi / p.sensor.points_per_beam;
        for (int64_t i = 0; i < f.points.size(); ++i) {
            const float* q = f.points.point(i);
            int r = f.points.ring[size_t(i)];
            ASSERT_LT(r, p.sensor.beams);
            ++per_beam[size_t(r)];
            double rho = std::hypot(double(q[0]), double(q[1]));
            ASSERT_NEAR(std::atan2(double(q[2]), rho), elev[size_t(r)], 2e-5) << "point " << i;
            double k = std::atan2(double(q[1]), double(q[0])) / step;  // on the azimuth grid
            ASSERT_NEAR(k, std::round(k), 2e-3 * (1 + 100 / std::max(rho, 1.0))) << "point " << i;
            ASSERT_GE(q[3], 0.f);
            ASSERT_LE(q[3], 1.f);
        }
        int full = 0;
        for (int b = 0; b < p.sensor.beams; ++b) {
            EXPECT_LE(per_beam[size_t(b)], p.sensor.points_per_beam);
            // A beam whose ground return is within range hits something on every ray.
            double ground_range = p.sensor.mount_height / std::sin(-elev[size_t(b)]);
            if (elev[size_t(b)] < -0.05 && ground_range < 0.8 * p.sensor.max_range) {
                EXPECT_EQ(per_beam[size_t(b)], p.sensor.points_per_beam) << "beam " << b;
                ++full;
            }
        }
        EXPECT_GT(full, p.sensor.beams / 2);
        // Points are in beam-major order (the ring never decreases).
        for (size_t i = 1; i < f.points.ring.size(); ++i) ASSERT_LE(f.points.ring[i - 1], f.points.ring[i]);
    }
}

TEST(Simulator, ListedElevationsAreUsedTopFirst) {
    SimProfile p = profiles::exact(profiles::kitti_like());
    p.sensor.beams = 4;
    p.sensor.elevation_list_deg = {-10, 2, -1, -20};
    p.sensor.points_per_beam = 360;
    SimFrame f = simulate_frame(p, 1, 0);
    std::vector<double> expect = {2, -1, -10, -20};
    std::vector<int> per_beam(4, 0);
    for (int64_t i = 0; i < f.points.size(); ++i) {
        const float* q = f.points.point(i);
        int r = f.points.ring[size_t(i)];
        ++per_beam[size_t(r)];
        EXPECT_NEAR(std::atan2(q[2], std::hypot(q[0], q[1])) * 180 / kPi, expect[size_t(r)], 1e-3);
    }
    EXPECT_EQ(per_beam[2], 360);
    EXPECT_EQ(per_beam[3], 360);
}

TEST(Simulator, DropoutRemovesItsFractionOfReturns) {
    SimProfile p = profiles::exact(profiles::waymo_like());
    SimFrame a = simulate_frame(p, 5, 0);
    p.sensor.dropout = 0.2;
    SimFrame b = simulate_frame(p, 5, 0);
    double ratio = double(b.points.size()) / double(a.points.size());
    EXPECT_NEAR(ratio, 0.8, 0.01);
}

TEST(Simulator, PartialAzimuthFovOnlyFiresInsideIt) {
    SimProfile p = profiles::exact(profiles::kitti_like());
    p.sensor.azimuth_fov_deg = {-60, 30};
    SimFrame f = simulate_frame(p, 2, 0);
    ASSERT_GT(f.points.size(), 0);
    for (int64_t i = 0; i < f.points.size(); ++i) {
        double az = std::atan2(f.points.point(i)[1], f.points.point(i)[0]) * 180 / kPi;
        ASSERT_GT(az, -60.0);
        ASSERT_LT(az, 30.0);
    }
    EXPECT_EQ(ray_azimuths(p.sensor).size(), size_t(std::lround(1863 * 90 / 360.0)));
}

TEST(Simulator, EveryBoxContainsItsPoints) {
    for (SimProfile p : {profiles::exact(profiles::waymo_like()), profiles::kitti_like(),
                         profiles::urban(profiles::exact(profiles::kitti_like()))}) {
        double tol = 1e-4 + 6 * p.sensor.range_noise_std;
        int with_points = 0;
        for (int frame = 0; frame < 3; ++frame) {
            SimFrame f = simulate_frame(p, 21, frame);
            std::map<int, int> count;
            for (int64_t i = 0; i < f.points.size(); ++i) {
                int o = f.point_object[size_t(i)];
                if (o < 0) continue;
                Box3D b = f.scene.objects[size_t(o)].box;
                b.l += 2 * tol;
                b.w += 2 * tol;
                b.h += 2 * tol;
                const float* q = f.points.point(i);
                ASSERT_TRUE(point_in_box(b, q[0], q[1], q[2])) << "frame " << frame << " point " << i;
                ++count[o];
            }
            for (size_t j = 0; j < f.label_object.size(); ++j) {
                int o = f.label_object[j];
                if (count[o] > 0) ++with_points;
                EXPECT_EQ(f.rays_hit[size_t(o)] >= count[o], true);
                // Labels convert back to the scene box (camera frame round trip).
                Box3D back = camera_to_lidar(f.labels[j].box, f.calib);
                const Box3D& b = f.scene.objects[size_t(o)].box;
                EXPECT_NEAR(back.x, b.x, 1e-6);
                EXPECT_NEAR(back.y, b.y, 1e-6);
                EXPECT_NEAR(back.z, b.z, 1e-6);
                EXPECT_NEAR(std::remainder(back.yaw - b.yaw, 2 * kPi), 0.0, 1e-9);
            }
        }
        EXPECT_GT(with_points, 10);
    }
}

TEST(Simulator, ObjectsRestOnTheGroundAndDoNotOverlap) {
    SimProfile p = profiles::waymo_like();
    SimFrame f = simulate_frame(p, 3, 0);
    const auto& obj = f.scene.objects;
    ASSERT_GE(obj.size(), 8u);
    for (const SceneObject& o : obj) EXPECT_NEAR(o.box.z - o.box.h / 2, f.scene.ground_z(o.box.x, o.box.y), 1e-9);
    // No corner of one box lies inside another (BEV), for every pair.
    for (size_t i = 0; i < obj.size(); ++i)
        for (size_t j = 0; j < obj.size(); ++j) {
            if (i == j) continue;
            Corners c = box_corners(obj[i].box);
            Box3D tall = obj[j].box;
            tall.h = 1000;
            for (const Vec3& v : c) EXPECT_FALSE(point_in_box(tall, v[0], v[1], tall.z));
        }
}

TEST(Simulator, LabelsFollowTheLabelledFov) {
    SimProfile k = profiles::kitti_like();
    int n = 0;
    for (int frame = 0; frame < 4; ++frame) {
        SimFrame f = simulate_frame(k, 9, frame);
        for (size_t j = 0; j < f.labels.size(); ++j) {
            const Box3D& b = f.scene.objects[size_t(f.label_object[j])].box;
            EXPECT_LE(std::fabs(std::atan2(b.y, b.x)) * 180 / kPi, 45.0 + 1e-9);
            EXPECT_GE(f.labels[j].occluded, 0);
            EXPECT_LE(f.labels[j].occluded, 3);
            EXPECT_NE(f.labels[j].bbox[3] - f.labels[j].bbox[1], 50.0);
            ++n;
        }
        for (const SceneObject& o : f.scene.objects)  // unlabelled objects exist outside the FOV
            if (!o.labelled) EXPECT_GT(std::fabs(std::atan2(o.box.y, o.box.x)) * 180 / kPi, 45.0 - 1e-9);
    }
    EXPECT_GT(n, 8);
    // 360-degree profile: objects behind the camera get OpenPCDet's dummy 50 px box.
    SimFrame w = simulate_frame(profiles::waymo_like(), 9, 0);
    int dummy = 0;
    for (size_t j = 0; j < w.labels.size(); ++j) {
        const Box3D& b = w.scene.objects[size_t(w.label_object[j])].box;
        if (b.x < -3) {
            EXPECT_EQ(w.labels[j].bbox, (std::array<double, 4>{0, 0, 50, 50}));
            EXPECT_EQ(w.labels[j].occluded, 0);
            EXPECT_EQ(w.labels[j].truncated, 0.0);
            ++dummy;
        }
    }
    EXPECT_GT(dummy, 0);
}

TEST(Simulator, OcclusionLevelFromVisibleRays) {
    EXPECT_EQ(occlusion_level(0, 0), 3);
    EXPECT_EQ(occlusion_level(10, 10), 0);
    EXPECT_EQ(occlusion_level(8, 10), 0);
    EXPECT_EQ(occlusion_level(5, 10), 1);
    EXPECT_EQ(occlusion_level(1, 10), 2);
    // A car straight behind another car is occluded more than the front one.
    SimProfile p = profiles::exact(profiles::kitti_like());
    p.scene.classes.clear();
    p.scene.buildings = p.scene.walls = p.scene.poles = p.scene.trees = {0, 0};
    Scene s;
    s.ground_c = -1.73;
    s.objects.push_back({"Car", Box3D{10, 0, -1.73 + 0.75, 4, 1.8, 1.5, 0}, true});
    s.objects.push_back({"Car", Box3D{16, 0.5, -1.73 + 0.75, 4, 1.8, 1.5, 0}, true});
    for (int o = 0; o < 2; ++o) {
        Primitive q;
        q.object = o;
        q.cx = s.objects[size_t(o)].box.x;
        q.cy = s.objects[size_t(o)].box.y;
        q.hx = 2;
        q.hy = 0.9;
        q.z0 = -1.73;
        q.z1 = -0.23;
        s.prims.push_back(q);
    }
    RayCaster rc(s);
    int hit[2] = {0, 0}, crossed[2] = {0, 0};
    std::vector<int32_t> cr;
    for (double az = -0.3; az < 0.3; az += 0.002)
        for (double el = -0.15; el < 0.0; el += 0.005) {
            Ray r = rc.make_ray(az, el);
            RayHit h = rc.cast(r, 100, 0);
            rc.crossed_objects(r, 100, &cr);
            for (int32_t o : cr) ++crossed[o];
            if (h.prim >= 0) ++hit[s.prims[size_t(h.prim)].object];
        }
    EXPECT_EQ(occlusion_level(hit[0], crossed[0]), 0);
    EXPECT_EQ(hit[0], crossed[0]);
    EXPECT_GE(occlusion_level(hit[1], crossed[1]), 1);
}

TEST(RayCaster, AnalyticDistances) {
    Scene s;
    s.ground_c = -2.0;
    Primitive box;  // 2 x 2 x 2 box centred 10 m ahead, rotated 90 deg (same shape)
    box.cx = 10;
    box.hx = 1;
    box.hy = 1;
    box.cos_yaw = 0;
    box.sin_yaw = 1;
    box.z0 = -1;
    box.z1 = 1;
    s.prims.push_back(box);
    Primitive cyl;  // radius 1 at 20 m to the left
    cyl.kind = Primitive::kCylinder;
    cyl.cx = 0;
    cyl.cy = 20;
    cyl.radius = 1;
    cyl.z0 = -2;
    cyl.z1 = 3;
    s.prims.push_back(cyl);
    RayCaster rc(s);
    RayHit h = rc.cast(rc.make_ray(0, 0), 100, 0);
    EXPECT_EQ(h.prim, 0);
    EXPECT_NEAR(h.t, 9.0, 1e-12);
    EXPECT_NEAR(h.cos_incidence, 1.0, 1e-12);
    h = rc.cast(rc.make_ray(kPi / 2, 0), 100, 0);
    EXPECT_EQ(h.prim, 1);
    EXPECT_NEAR(h.t, 19.0, 1e-12);
    h = rc.cast(rc.make_ray(kPi / 2, 0.1), 100, 0);  // over the box-free side, cylinder top at z=3
    EXPECT_EQ(h.prim, 1);
    EXPECT_NEAR(h.t * std::cos(0.1), 19.0, 0.05);
    h = rc.cast(rc.make_ray(-kPi / 2, -0.2), 100, 0);  // ground
    EXPECT_EQ(h.prim, -1);
    EXPECT_NEAR(h.t, 2.0 / std::sin(0.2), 1e-9);
    EXPECT_NEAR(h.cos_incidence, std::sin(0.2), 1e-12);
    h = rc.cast(rc.make_ray(-kPi / 2, -0.2), 100, 0.5);  // raised ground
    EXPECT_NEAR(h.t, 1.5 / std::sin(0.2), 1e-9);
    h = rc.cast(rc.make_ray(kPi, 0.1), 100, 0);  // sky
    EXPECT_EQ(h.prim, -2);
    h = rc.cast(rc.make_ray(0, std::atan2(1.5, 9.0)), 100, 0);  // over the box top: ground beyond? no, sky
    EXPECT_EQ(h.prim, -2);
}

TEST(Simulator, WrittenFramesLoadWithTheCameraFovCrop) {
    namespace fs = std::filesystem;
    std::string root = fs::temp_directory_path() / ("lsf_simfov_" + std::to_string(::getpid()));
    for (const char* d : {"velodyne", "ring", "label_2", "calib", "image_2"})
        fs::create_directories(root + "/training/" + d);
    SimFrame f = simulate_frame(profiles::kitti_like(), 4, 0);
    write_sim_frame(root, "000000", f);
    std::vector<uint8_t> png = read_file_bytes(root + "/training/image_2/000000.png");
    EXPECT_LT(png.size(), 1000u);
    EXPECT_EQ(read_png_size(root + "/training/image_2/000000.png"), (std::array<int, 2>{1242, 375}));
    KittiDatasetOptions o;
    o.split = kAllFrames;  // no ImageSets here
    o.fov_points_only = true;
    KittiFrame k = KittiDataset(root, o).load(0);
    EXPECT_EQ(k.image_width, 1242);
    EXPECT_GT(k.points.size(), 10000);
    EXPECT_LT(k.points.size(), f.points.size() / 3);  // about a quarter of the turn is in the camera
    for (int64_t i = 0; i < k.points.size(); ++i) {
        Vec3 uvd = rect_to_image(
            lidar_to_rect({k.points.point(i)[0], k.points.point(i)[1], k.points.point(i)[2]}, k.calib), k.calib);
        ASSERT_GE(uvd[2], 0);
        ASSERT_GE(uvd[0], 0);
        ASSERT_LT(uvd[0], 1242);
    }
    ASSERT_EQ(k.objects.size(), f.labels.size());
    EXPECT_EQ(k.points.ring.size(), size_t(k.points.size()));  // the ring file follows the crop
    fs::remove_all(root);
}

TEST(Simulator, ScanOrderOfSimulatedFramesMatchesTheRingFile) {
    // The simulator fires each beam counter-clockwise from azimuth 0, as a raw KITTI scan, so the
    // scan-order labelling of lib/beams recovers the ring from the point order alone.
    for (int frame = 0; frame < 3; ++frame) {
        SimFrame f = simulate_frame(profiles::kitti_like(), 13, frame);
        PointCloud bare = f.points;
        bare.ring.clear();
        beams::BeamLabels l = beams::label_beams(bare, beams::BeamMethod::Scan, 64, 64);
        EXPECT_EQ(l.ring, f.points.ring) << "frame " << frame;
    }
}
