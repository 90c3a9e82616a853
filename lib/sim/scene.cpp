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

namespace lsf::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

// An occupied footprint: oriented rectangle (centre, half sizes, yaw) over a height range.
struct Footprint {
    double cx, cy, hx, hy, yaw, z0, z1;
};

bool rects_overlap(const Footprint& a, const Footprint& b, double margin) {
    if (a.z1 <= b.z0 || b.z1 <= a.z0) return false;
    double dx = b.cx - a.cx, dy = b.cy - a.cy;
    double r2 = std::hypot(a.hx, a.hy) + std::hypot(b.hx, b.hy) + 2 * margin;
    if (dx * dx + dy * dy > r2 * r2) return false;
    const Footprint* f[2] = {&a, &b};
    for (int i = 0; i < 2; ++i) {  // separating axes: the two axes of each rectangle
        for (int k = 0; k < 2; ++k) {
            double ang = f[i]->yaw + k * kPi / 2;
            double ax = std::cos(ang), ay = std::sin(ang);
            double proj_a = std::fabs(a.hx * (std::cos(a.yaw) * ax + std::sin(a.yaw) * ay)) +
                            std::fabs(a.hy * (-std::sin(a.yaw) * ax + std::cos(a.yaw) * ay));
            double proj_b = std::fabs(b.hx * (std::cos(b.yaw) * ax + std::sin(b.yaw) * ay)) +
                            std::fabs(b.hy * (-std::sin(b.yaw) * ax + std::cos(b.yaw) * ay));
            if (std::fabs(dx * ax + dy * ay) > proj_a + proj_b + 2 * margin) return false;
        }
    }
    return true;
}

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
    bool is_free(const Footprint& f, double margin) const {
        for (const Footprint& o : occupied_)
            if (rects_overlap(f, o, margin)) return false;
        return true;
    }
    bool in_label_fov(double x, double y) const;
    void add_box(int obj, float refl, double cx, double cy, double yaw, double lx0, double lx1, double ly0, double ly1,
                 double z0, double z1);
    void add_cylinder(int obj, float refl, double cx, double cy, double r, double z0, double z1);
    void add_clutter();
    void add_buildings_and_walls();
    void add_poles_and_trees();
    void add_class_objects(const ClassSpec& c);
    bool place_object(const ClassSpec& c, bool labelled);
    void build_shape(int obj);

    const SimProfile& p_;
    lsf::Rng rng_;
    RoadLayout road_;
    Scene scene_;
    std::vector<Footprint> occupied_;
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

bool SceneBuilder::in_label_fov(double x, double y) const {
    const auto& f = p_.scene.label_fov_deg;
    if (f[1] - f[0] >= 360.0 - 1e-9) return true;
    double az = std::atan2(y, x) * 180.0 / kPi;
    for (double off : {-360.0, 0.0, 360.0})
        if (az + off >= f[0] && az + off <= f[1]) return true;
    return false;
}

void SceneBuilder::add_box(int obj, float refl, double cx, double cy, double yaw, double lx0, double lx1, double ly0,
                           double ly1, double z0, double z1) {
    Primitive q;
    q.kind = Primitive::kBox;
    q.object = obj;
    q.reflectivity = refl;
    q.cos_yaw = std::cos(yaw);
    q.sin_yaw = std::sin(yaw);
    double mx = 0.5 * (lx0 + lx1), my = 0.5 * (ly0 + ly1);
    q.cx = cx + mx * q.cos_yaw - my * q.sin_yaw;
    q.cy = cy + mx * q.sin_yaw + my * q.cos_yaw;
    q.hx = 0.5 * (lx1 - lx0);
    q.hy = 0.5 * (ly1 - ly0);
    q.z0 = z0;
    q.z1 = z1;
    scene_.prims.push_back(q);
}

void SceneBuilder::add_cylinder(int obj, float refl, double cx, double cy, double r, double z0, double z1) {
    Primitive q;
    q.kind = Primitive::kCylinder;
    q.object = obj;
    q.reflectivity = refl;
    q.cx = cx;
    q.cy = cy;
    q.radius = r;
    q.z0 = z0;
    q.z1 = z1;
    scene_.prims.push_back(q);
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
    if (!is_free(f, 0.3)) return false;
    occupied_.push_back(f);
    SceneObject o;
    o.type = c.name;
    o.box = Box3D{x, y, zb + h / 2, l, w, h, yaw};
    o.labelled = labelled;
    scene_.objects.push_back(o);
    build_shape(int(scene_.objects.size()) - 1);
    return true;
}

// The solids of one object, all inside its box (local frame: x along the heading).
void SceneBuilder::build_shape(int obj) {
    const SceneObject& o = scene_.objects[size_t(obj)];
    const Box3D& b = o.box;
    double l = b.l, w = b.w, h = b.h, zb = b.z - h / 2, yaw = b.yaw;
    auto local = [&](double lx, double ly, double* x, double* y) {
        *x = b.x + lx * std::cos(yaw) - ly * std::sin(yaw);
        *y = b.y + lx * std::sin(yaw) + ly * std::cos(yaw);
    };
    if (o.type == "Car") {
        float paint = float(rng_.uniform(0.15, 0.9));
        add_box(obj, paint, b.x, b.y, yaw, -l / 2, l / 2, -w / 2, w / 2, zb + 0.15 * h, zb + 0.6 * h);
        // The cabin sits toward the rear as on real cars (trunk 0-22 % of the length, hood 25-38 %):
        // front and back differ, which is what a direction classifier learns from.
        double c0 = -l / 2 + rng_.uniform(0.0, 0.22) * l, c1 = l / 2 - rng_.uniform(0.25, 0.38) * l;
        add_box(obj, 0.1f, b.x, b.y, yaw, c0, c1, -0.44 * w, 0.44 * w, zb + 0.6 * h, zb + h);
        double wl = std::min(0.7, 0.18 * l), ww = 0.2 * w;
        for (double sx : {-1.0, 1.0})
            for (double sy : {-1.0, 1.0}) {
                double mx = sx * 0.32 * l, my = sy * (w / 2 - ww / 2);
                add_box(obj, 0.05f, b.x, b.y, yaw, mx - wl / 2, mx + wl / 2, my - ww / 2, my + ww / 2, zb,
                        zb + 0.2 * h);
            }
    } else if (o.type == "Pedestrian") {
        float cloth = float(rng_.uniform(0.2, 0.6));
        for (double s : {-1.0, 1.0}) {  // legs, one forward, one back
            double mx = s * rng_.uniform(0.0, 0.15) * l, my = s * 0.22 * w;
            add_box(obj, cloth, b.x, b.y, yaw, mx - 0.17 * l, mx + 0.17 * l, my - 0.14 * w, my + 0.14 * w, zb,
                    zb + 0.47 * h);
        }
        add_box(obj, cloth, b.x, b.y, yaw, -0.2 * l, 0.2 * l, -0.45 * w, 0.45 * w, zb + 0.47 * h, zb + 0.85 * h);
        double hx, hy;
        local(0, 0, &hx, &hy);
        add_cylinder(obj, 0.3f, hx, hy, std::min(0.11, 0.2 * w), zb + 0.85 * h, zb + h);
    } else {
        float paint = float(rng_.uniform(0.3, 0.8));
        add_box(obj, paint, b.x, b.y, yaw, -l / 2, l / 2, -0.06, 0.06, zb, zb + 0.55 * h);  // bike
        add_box(obj, 0.4f, b.x, b.y, yaw, -0.05 * l, 0.15 * l, -0.35 * w, 0.35 * w, zb + 0.25 * h,
                zb + 0.55 * h);  // legs
        add_box(obj, 0.4f, b.x, b.y, yaw, -0.15 * l, 0.12 * l, -0.45 * w, 0.45 * w, zb + 0.55 * h,
                zb + 0.88 * h);  // torso
        double hx, hy;
        local(0.0, 0, &hx, &hy);
        add_cylinder(obj, 0.3f, hx, hy, std::min(0.11, 0.2 * w), zb + 0.88 * h, zb + h);
    }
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

Scene generate_scene(const SimProfile& profile, uint64_t seed) { return SceneBuilder(profile, seed).build(); }

}  // namespace lsf::sim
