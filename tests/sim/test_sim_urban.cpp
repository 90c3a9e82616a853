// Tests of the "urban" scene model, parametric vehicles and sim-stats (docs/simulator.md):
// determinism across thread counts, label boxes that enclose (and touch) every solid of their
// object (their points: Simulator.EveryBoxContainsItsPoints), glass dropout, and dataset statistics
// on a hand-built fixture.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <set>
#include <unistd.h>

#include "lib/geometry/transforms.h"
#include "lib/io/kitti.h"
#include "lib/sim/sim_stats.h"
#include "lib/sim/simulator.h"
#include "lib/sim/vehicle.h"
#include "tests/sim/sim_test_profiles.h"

#ifdef _OPENMP
#include <omp.h>
#endif

using namespace lsf;
using namespace lsf::sim;

namespace {
void set_threads(int n) {
#ifdef _OPENMP
    omp_set_num_threads(n);
#else
    (void)n;
#endif
}

bool same_points(const SimFrame& a, const SimFrame& b) {
    return a.points.data.size() == b.points.data.size() && a.points.ring == b.points.ring &&
           a.point_object == b.point_object &&
           std::memcmp(a.points.data.data(), b.points.data.data(), a.points.data.size() * sizeof(float)) == 0 &&
           a.labels.size() == b.labels.size();
}
}  // namespace

TEST(UrbanScene, SameSeedSameBytesOnAnyThreadCount) {
    SimProfile p = profiles::urban(profiles::waymo_like());
    set_threads(1);
    SimFrame a = simulate_frame(p, 7, 3);
    set_threads(2);
    SimFrame b = simulate_frame(p, 7, 3);
    set_threads(4);
    SimFrame c = simulate_frame(p, 7, 3);
    EXPECT_GT(a.points.size(), 50000);
    EXPECT_TRUE(same_points(a, b));
    EXPECT_TRUE(same_points(a, c));
    EXPECT_FALSE(same_points(a, simulate_frame(p, 7, 4)));
    // The urban model is a different generator: same seed, other scene than the simple model.
    SimProfile simple = profiles::waymo_like();
    EXPECT_NE(generate_scene(simple, 11).prims.size(), generate_scene(p, 11).prims.size());
}

TEST(UrbanScene, HasItsStreetFurniture) {
    SimProfile p = profiles::urban(profiles::kitti_like());
    int porous = 0, glass = 0, vehicles = 0, ego = 0;
    for (uint64_t seed = 0; seed < 4; ++seed) {
        Scene s = generate_scene(p, seed);
        for (const Primitive& q : s.prims) {
            porous += q.scatter > 0;
            glass += q.object >= 0 && q.drop > 0;
            ego += q.object < 0 && q.drop == 1.0f && std::fabs(q.cx) < 1.5 && std::fabs(q.cy) < 0.1;
        }
        for (const SceneObject& o : s.objects) vehicles += o.type == "Car";
    }
    EXPECT_GT(porous, 4 * 15);      // tree crowns (2 per tree) and hedges
    EXPECT_EQ(glass, 3 * vehicles);  // three glass steps per parametric car
    EXPECT_EQ(ego, 4);              // the ego roof, once per scene
}

TEST(ParametricVehicle, SolidsFillTheLabelBoxTightly) {
    SceneSpec spec;
    ClassSpec car = default_class("Car");
    lsf::Rng rng(3);
    std::set<int> types;
    for (int i = 0; i < 40; ++i) {
        VehicleShape v = sample_vehicle(spec, car, rng);
        types.insert(int(v.type));
        Box3D b{5, -3, 0.4, v.l, v.w, v.h, 0.7 - 0.1 * i};
        Scene s;
        add_vehicle(&s, 0, b, v, 0.8);
        double lo[3] = {1e9, 1e9, 1e9}, hi[3] = {-1e9, -1e9, -1e9};
        double c = std::cos(b.yaw), sn = std::sin(b.yaw);
        for (const Primitive& q : s.prims) {
            ASSERT_EQ(q.kind, Primitive::kBox);
            for (double sx : {-1.0, 1.0})
                for (double sy : {-1.0, 1.0}) {
                    double x = q.cx + sx * q.hx * q.cos_yaw - sy * q.hy * q.sin_yaw - b.x;
                    double y = q.cy + sx * q.hx * q.sin_yaw + sy * q.hy * q.cos_yaw - b.y;
                    double lx = x * c + y * sn, ly = -x * sn + y * c;  // box frame
                    lo[0] = std::min(lo[0], lx), hi[0] = std::max(hi[0], lx);
                    lo[1] = std::min(lo[1], ly), hi[1] = std::max(hi[1], ly);
                }
            lo[2] = std::min(lo[2], q.z0), hi[2] = std::max(hi[2], q.z1);
        }
        const double half[3] = {b.l / 2, b.w / 2, b.h / 2}, mid[3] = {0, 0, b.z};
        for (int k = 0; k < 3; ++k) {  // every solid inside, and the solids reach all six faces
            EXPECT_NEAR(lo[k], mid[k] - half[k], 1e-9) << "vehicle " << i << " axis " << k;
            EXPECT_NEAR(hi[k], mid[k] + half[k], 1e-9) << "vehicle " << i << " axis " << k;
        }
    }
    EXPECT_EQ(types.size(), 4u);  // sedan, hatchback, SUV and van all occur
}

TEST(UrbanScene, GlassDropsItsFractionOfRays) {
    SimProfile p = profiles::urban(profiles::exact(profiles::kitti_like()));
    auto car_points = [&](double glass) {
        p.scene.glass_dropout = glass;
        SimFrame f = simulate_frame(p, 5, 0);
        int64_t n = 0;
        for (int32_t o : f.point_object) n += o >= 0 && f.scene.objects[size_t(o)].type == "Car";
        return std::pair<int64_t, SimFrame>(n, std::move(f));
    };
    auto [n0, f0] = car_points(0.0);
    auto [n1, f1] = car_points(1.0);
    auto [nh, fh] = car_points(0.5);
    ASSERT_GT(n0 - n1, 200) << "too few glass returns to measure";
    // Half the glass returns survive at 0.5 (binomial: 4 standard deviations of slack).
    double g = double(n0 - n1), sd = std::sqrt(g * 0.25);
    EXPECT_NEAR(double(nh - n1), 0.5 * g, 4 * sd);
    // Rays that do not hit glass are untouched: the all-glass-lost frame is a subset.
    std::set<std::array<float, 3>> all;
    for (int64_t i = 0; i < f0.points.size(); ++i) all.insert({f0.points.point(i)[0], f0.points.point(i)[1], f0.points.point(i)[2]});
    for (int64_t i = 0; i < f1.points.size(); ++i)
        ASSERT_TRUE(all.count({f1.points.point(i)[0], f1.points.point(i)[1], f1.points.point(i)[2]})) << i;
    EXPECT_EQ(f0.points.size() - f1.points.size(), n0 - n1);
}

TEST(SimStats, HandCheckedFixture) {
    namespace fs = std::filesystem;
    std::string root = fs::temp_directory_path() / ("lsf_simstats_" + std::to_string(::getpid()));
    fs::remove_all(root);
    for (const char* d : {"velodyne", "ring", "label_2", "calib"}) fs::create_directories(root + "/training/" + d);
    PointCloud pc;
    auto add = [&](double x, double y, double z, uint8_t ring) {
        pc.data.insert(pc.data.end(), {float(x), float(y), float(z), 0.5f});
        pc.ring.push_back(ring);
    };
    for (int k = 0; k < 50; ++k) {  // flat ground at -1.73: 50 points at 4 m, 50 at 12 m (ring 1)
        double a = 2 * 3.14159265358979 * k / 50;
        add(4 * std::cos(a), 4 * std::sin(a), -1.73, 1);
        add(12 * std::cos(a + 0.03), 12 * std::sin(a + 0.03), -1.73, 1);
    }
    for (int k = 0; k < 10; ++k) add(15.55 + 0.1 * k, -0.45 + 0.1 * k, -1.0, 0);  // inside the car
    for (int k = 0; k < 10; ++k) add(55, -5 + k, 2.0, 0);                          // a far wall
    write_kitti_velodyne(root + "/training/velodyne/000000.bin", pc);
    write_kitti_ring(root + "/training/ring/000000.bin", pc.ring);
    Calib calib = simulator_calib();
    write_kitti_calib(root + "/training/calib/000000.txt", calib);
    KittiObject car, ped;
    car.type = "Car";
    car.box = lidar_to_camera(Box3D{16, 0, -0.98, 4, 1.8, 1.5, 0}, calib);
    ped.type = "Pedestrian";  // not counted
    ped.box = lidar_to_camera(Box3D{55, 0, 2, 1, 1, 2, 0}, calib);
    write_kitti_label(root + "/training/label_2/000000.txt", {car, ped});

    DatasetStats s = dataset_stats(root);
    EXPECT_EQ(s.frames, 1);
    EXPECT_DOUBLE_EQ(s.points_per_frame, 120);
    EXPECT_EQ(s.beam_source, "ring");
    ASSERT_EQ(s.points_per_beam.size(), 2u);
    EXPECT_DOUBLE_EQ(s.points_per_beam[0], 20);
    EXPECT_DOUBLE_EQ(s.points_per_beam[1], 100);
    EXPECT_NEAR(s.ground_fraction, 100.0 / 120, 1e-12);
    std::vector<double> want = {50 / 120., 0, 50 / 120., 10 / 120., 0, 0, 0, 10 / 120., 0, 0};
    ASSERT_EQ(s.range_fraction.size(), want.size());
    for (size_t k = 0; k < want.size(); ++k) EXPECT_NEAR(s.range_fraction[k], want[k], 1e-12) << "bin " << k;
    ASSERT_EQ(s.cars.size(), 6u);
    EXPECT_EQ(s.cars[1], 1);  // [10, 20) m
    EXPECT_DOUBLE_EQ(s.car_points[1], 10);
    EXPECT_EQ(s.cars[0] + s.cars[2] + s.cars[3] + s.cars[4] + s.cars[5], 0);
    std::vector<double> plane;
    EXPECT_EQ(count_ground_points(pc, 0.2, &plane), 100);
    EXPECT_NEAR(plane[2], -1.73, 1e-5);
    EXPECT_NE(format_stats(s, "fixture").find("ground fraction 0.833"), std::string::npos);
    fs::remove_all(root);
}
