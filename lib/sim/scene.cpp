// Street-scene generation (docs/simulator.md). The road runs along a
// random direction psi through the sensor; road coordinates (u along, v across to the left) map
// to the LiDAR frame by a rotation. Layout across the road, right to left: sidewalk, parked row,
// same-direction lanes (the ego lane at v = 0), opposite lanes, parked row, sidewalk; buildings
// and walls behind the sidewalks. Objects never overlap (oriented-rectangle test with a margin
// and a height range) and never cover the ego vehicle.
#include "lib/sim/scene.h"

#include <algorithm>
#include <cmath>

#include "lib/core/rng.h"
#include "lib/sim/scene_build.h"
#include "lib/sim/vehicle.h"

namespace lsf::sim {

namespace {

using detail::Footprint;
using detail::kPi;

// Cross-section of the road at one frame.
struct RoadLayout {
    double psi = 0;  // road direction in the LiDAR frame
    double lane_w = 3.5;
    std::vector<double> lane_v, lane_dir;  // lane centres and directions (0 or pi)
    double edge_right = 0, edge_left = 0;  // road edges (v)
    double park = 2.2;                     // parked-row width beyond each edge
    double walk_right = 3, walk_left = 3;  // sidewalk widths
};

class SceneBuilder {
public:
    SceneBuilder(const SimProfile& p, uint64_t seed) : p_(p), rng_(seed) {}
    Scene build();

private:
    void make_road();
    void to_lidar(double u, double v, double* x, double* y) const {
        double c = std::cos(road_.psi), s = std::sin(road_.psi);
        *x = u * c - v * s;
        *y = u * s + v * c;
    }
    bool is_free(const Footprint& f, double margin) const { return detail::is_free(occupied_, f, margin); }
    bool in_label_fov(double x, double y) const { return detail::in_label_fov(p_.scene, x, y); }
    void add_box(int obj, float refl, double cx, double cy, double yaw, double lx0, double lx1, double ly0, double ly1,
                 double z0, double z1);
    void add_cylinder(int obj, float refl, double cx, double cy, double r, double z0, double z1);
    void add_clutter();
    void add_buildings_and_walls();
    void add_poles_and_trees();
    void add_class_objects(const ClassSpec& c);
    bool place_object(const ClassSpec& c, bool labelled);

    const SimProfile& p_;
    lsf::Rng rng_;
    RoadLayout road_;
    Scene scene_;
    std::vector<Footprint> occupied_;
    VehicleShape vehicle_;  // parametric vehicles: the shape sampled for the car being placed
};

void SceneBuilder::make_road() {
    road_.psi = rng_.uniform(-0.2, 0.2);
    road_.lane_w = rng_.uniform(3.2, 3.8);
    int n_same = int(rng_.integer(1, 2)), n_opp = int(rng_.integer(1, 2));
    for (int k = 0; k < n_same; ++k) {
        road_.lane_v.push_back(-k * road_.lane_w);
        road_.lane_dir.push_back(0);
    }
    for (int k = 1; k <= n_opp; ++k) {
        road_.lane_v.push_back(k * road_.lane_w);
        road_.lane_dir.push_back(kPi);
    }
    road_.edge_right = -(n_same - 0.5) * road_.lane_w;
    road_.edge_left = (n_opp + 0.5) * road_.lane_w;
    road_.walk_right = rng_.uniform(2.5, 4.5);
    road_.walk_left = rng_.uniform(2.5, 4.5);
}

void SceneBuilder::add_box(int obj, float refl, double cx, double cy, double yaw, double lx0, double lx1, double ly0,
                           double ly1, double z0, double z1) {
    detail::add_box(&scene_, obj, refl, cx, cy, yaw, lx0, lx1, ly0, ly1, z0, z1);
}

void SceneBuilder::add_cylinder(int obj, float refl, double cx, double cy, double r, double z0, double z1) {
    detail::add_cylinder(&scene_, obj, refl, cx, cy, r, z0, z1);
}

// Buildings and walls behind the sidewalks, poles and trees on them.
void SceneBuilder::add_clutter() {
    add_buildings_and_walls();
    add_poles_and_trees();
}

void SceneBuilder::add_buildings_and_walls() {
    const SceneSpec& s = p_.scene;
    double R = s.label_max_range;
    auto side_line = [&](bool left) {
        return left ? road_.edge_left + road_.park + road_.walk_left : road_.edge_right - road_.park - road_.walk_right;
    };
    int nb = int(rng_.integer(s.buildings[0], s.buildings[1]));
    for (int i = 0, tries = 0; i < nb && tries < 50 * (nb + 1); ++tries) {
        bool left = rng_.bernoulli(0.5);
        double len = rng_.uniform(8, 30), depth = rng_.uniform(6, 15), hgt = rng_.uniform(4, 18);
        double u = rng_.uniform(-R, R), gap = rng_.uniform(0.0, 3.0);
        double v = left ? side_line(true) + gap + depth / 2 : side_line(false) - gap - depth / 2;
        double x, y, yaw = road_.psi + rng_.normal(0, 0.03);
        to_lidar(u, v, &x, &y);
        double zb = scene_.ground_z(x, y) - 0.5;  // foundations below a sloped ground
        Footprint f{x, y, len / 2, depth / 2, yaw, zb, zb + hgt + 0.5};
        if (!is_free(f, 0.5)) continue;
        occupied_.push_back(f);
        add_box(-1, float(rng_.uniform(0.15, 0.6)), x, y, yaw, -len / 2, len / 2, -depth / 2, depth / 2, zb,
                zb + hgt + 0.5);
        ++i;
    }
    int nw = int(rng_.integer(s.walls[0], s.walls[1]));
    for (int i = 0, tries = 0; i < nw && tries < 50 * (nw + 1); ++tries) {
        bool left = rng_.bernoulli(0.5);
        double len = rng_.uniform(5, 20), hgt = rng_.uniform(0.8, 2.5);
        double u = rng_.uniform(-R, R), v = left ? side_line(true) + 0.3 : side_line(false) - 0.3;
        double x, y, yaw = road_.psi;
        to_lidar(u, v, &x, &y);
        double zb = scene_.ground_z(x, y) - 0.3;
        Footprint f{x, y, len / 2, 0.15, yaw, zb, zb + hgt + 0.3};
        if (!is_free(f, 0.2)) continue;
        occupied_.push_back(f);
        add_box(-1, float(rng_.uniform(0.2, 0.5)), x, y, yaw, -len / 2, len / 2, -0.15, 0.15, zb, zb + hgt + 0.3);
        ++i;
    }
}

void SceneBuilder::add_poles_and_trees() {
    const SceneSpec& s = p_.scene;
    double R = s.label_max_range;
    int np = int(rng_.integer(s.poles[0], s.poles[1]));
    for (int i = 0, tries = 0; i < np && tries < 50 * (np + 1); ++tries) {
        bool left = rng_.bernoulli(0.5);
        double r = rng_.uniform(0.08, 0.2), hgt = rng_.uniform(3, 9);
        double u = rng_.uniform(-R, R);
        double v = left ? road_.edge_left + road_.park + 0.4 : road_.edge_right - road_.park - 0.4;
        double x, y;
        to_lidar(u, v, &x, &y);
        double zb = scene_.ground_z(x, y) - 0.2;
        Footprint f{x, y, r, r, 0, zb, zb + hgt};
        if (!is_free(f, 0.3)) continue;
        occupied_.push_back(f);
        add_cylinder(-1, 0.6f, x, y, r, zb, zb + hgt);
        ++i;
    }
    int nt = int(rng_.integer(s.trees[0], s.trees[1]));
    for (int i = 0, tries = 0; i < nt && tries < 50 * (nt + 1); ++tries) {
        bool left = rng_.bernoulli(0.5);
        double rt = rng_.uniform(0.12, 0.3), trunk = rng_.uniform(2.4, 3.4);
        double rc = rng_.uniform(1.2, 3.0), top = trunk + rng_.uniform(1.5, 5.0);
        double u = rng_.uniform(-R, R);
        double walk = left ? road_.walk_left : road_.walk_right;
        double off = road_.park + rng_.uniform(0.8, std::max(0.9, walk - 0.5));
        double v = left ? road_.edge_left + off : road_.edge_right - off;
        double x, y;
        to_lidar(u, v, &x, &y);
        double g = scene_.ground_z(x, y);
        Footprint ft{x, y, rt, rt, 0, g - 0.2, g + trunk}, fc{x, y, rc, rc, 0, g + trunk, g + top};
        if (!is_free(ft, 0.3) || !is_free(fc, 0.1)) continue;
        occupied_.push_back(ft);
        occupied_.push_back(fc);
        add_cylinder(-1, 0.35f, x, y, rt, g - 0.2, g + trunk);
        add_cylinder(-1, 0.25f, x, y, rc, g + trunk, g + top);
        ++i;
    }
}

// Samples a pose for one object of class c (road-like placement) and adds it when it fits.
bool SceneBuilder::place_object(const ClassSpec& c, bool labelled) {
    double R = p_.scene.label_max_range;
    double l = std::max(0.3, rng_.normal(c.length[0], c.length[1]));
    double w = std::max(0.2, rng_.normal(c.width[0], c.width[1]));
    double h = std::max(0.5, rng_.normal(c.height[0], c.height[1]));
    bool parametric = c.name == "Car" && p_.scene.vehicle_model == "parametric";
    if (parametric) {
        vehicle_ = sample_vehicle(p_.scene, c, rng_);
        l = vehicle_.l, w = vehicle_.w, h = vehicle_.h;
    }
    double u = rng_.uniform(-R, R), v = 0, heading = 0;
    double road_w = road_.edge_left - road_.edge_right;
    if (c.name == "Car") {
        if (rng_.bernoulli(p_.scene.parked_fraction)) {
            bool left = rng_.bernoulli(0.5);
            v = left ? road_.edge_left + road_.park / 2 : road_.edge_right - road_.park / 2;
            heading = (left ? kPi : 0) + rng_.normal(0, 0.08) + (rng_.bernoulli(0.15) ? kPi : 0);
        } else {
            size_t k = size_t(rng_.integer(0, int64_t(road_.lane_v.size()) - 1));
            v = road_.lane_v[k] + rng_.normal(0, 0.25);
            heading = road_.lane_dir[k] + rng_.normal(0, 0.04);
        }
    } else if (c.name == "Pedestrian") {
        if (rng_.bernoulli(0.75)) {
            bool left = rng_.bernoulli(0.5);
            double walk = left ? road_.walk_left : road_.walk_right;
            double off = road_.park + rng_.uniform(0.3, walk - 0.3);
            v = left ? road_.edge_left + off : road_.edge_right - off;
            heading = rng_.uniform(-kPi, kPi);
        } else {
            v = road_.edge_right + rng_.uniform(0, road_w);
            heading = (rng_.bernoulli(0.5) ? kPi / 2 : -kPi / 2) + rng_.normal(0, 0.3);
        }
    } else {  // Cyclist: near the road edges, along the road
        bool left = rng_.bernoulli(0.5);
        v = left ? road_.edge_left - 0.7 : road_.edge_right + 0.7;
        heading = (left ? kPi : 0) + rng_.normal(0, 0.1);
    }
    double x, y;
    to_lidar(u, v, &x, &y);
    double range = std::hypot(x, y);
    if (range > R || range < 3.0 || in_label_fov(x, y) != labelled) return false;
    double yaw = std::remainder(heading + road_.psi, 2 * kPi);
    double zb = scene_.ground_z(x, y);
    Footprint f{x, y, l / 2, w / 2, yaw, zb, zb + h};
    SceneObject o{c.name, Box3D{x, y, zb + h / 2, l, w, h, yaw}, labelled};
    return detail::add_object_if_free(&scene_, &occupied_, f, o, p_.scene, vehicle_, rng_);
}

void SceneBuilder::add_class_objects(const ClassSpec& c) {
    int n = int(rng_.integer(c.count[0], c.count[1]));
    for (int i = 0, tries = 0; i < n && tries < 200 * (n + 1); ++tries) i += place_object(c, true);
    // Unlabelled objects outside a partial labelled FOV, at about the same density.
    double fov = p_.scene.label_fov_deg[1] - p_.scene.label_fov_deg[0];
    if (fov < 360.0 - 1e-9) {
        int m = int(std::lround(n * std::min(2.0, (360.0 - fov) / fov)));
        for (int i = 0, tries = 0; i < m && tries < 200 * (m + 1); ++tries) i += place_object(c, false);
    }
}

Scene SceneBuilder::build() {
    double s = p_.scene.slope_deg_max * kPi / 180.0;
    scene_.ground_a = std::tan(rng_.uniform(-s, s));
    scene_.ground_b = std::tan(rng_.uniform(-s, s));
    scene_.ground_c = -p_.sensor.mount_height;
    scene_.ground_reflectivity = float(rng_.uniform(0.12, 0.3));
    make_road();
    occupied_.push_back(Footprint{0, 0, 2.6, 1.2, 0, -100, 100});  // the ego vehicle
    add_clutter();
    std::vector<ClassSpec> classes = p_.scene.classes.empty() ? default_classes() : p_.scene.classes;
    for (const ClassSpec& c : classes) add_class_objects(c);
    return std::move(scene_);
}

}  // namespace

Scene generate_scene(const SimProfile& profile, uint64_t seed) {
    if (profile.scene.model == "urban") return generate_urban_scene(profile, seed);
    return SceneBuilder(profile, seed).build();
}

}  // namespace lsf::sim
