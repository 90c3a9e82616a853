// The "urban" street-scene generator (scene.model: urban; docs/simulator.md). The road centreline
// is a circular arc through the sensor (curvature up to scene.curvature_max; 0 = straight),
// road coordinates (u along the arc, v across to the left) map to the LiDAR frame along it.
// Layout across the road as in the simple model (lanes, parked rows, sidewalks), plus: raised
// sidewalks behind a kerb, an optional cross street (junction) with its own traffic, parked
// rows filled car after car, continuous building rows with facades (pilasters and glass window
// bands), walls, see-through fences and hedges in the gaps, trees with porous crowns, lamp posts.
#include <algorithm>
#include <cmath>

#include "lib/core/rng.h"
#include "lib/sim/scene_build.h"
#include "lib/sim/vehicle.h"

namespace lsf::sim {

namespace {

using detail::add_box;
using detail::add_cylinder;
using detail::Footprint;
using detail::kPi;

class UrbanBuilder {
public:
    UrbanBuilder(const SimProfile& p, uint64_t seed) : p_(p), s_(p.scene), rng_(seed) {}
    Scene build();

private:
    void to_lidar(double u, double v, double* x, double* y) const {
        double lx = u, ly = v;
        if (std::fabs(kappa_) > 1e-9) {
            double a = kappa_ * u;
            lx = std::sin(a) / kappa_ - v * std::sin(a);
            ly = (1 - std::cos(a)) / kappa_ + v * std::cos(a);
        }
        double c = std::cos(psi_), s = std::sin(psi_);
        *x = lx * c - ly * s;
        *y = lx * s + ly * c;
    }
    double heading_at(double u) const { return psi_ + kappa_ * u; }
    bool in_junction(double u, double margin) const { return junction_ && std::fabs(u - ju_) < jw_ + margin; }
    bool in_label_fov(double x, double y) const { return detail::in_label_fov(s_, x, y); }
    bool is_free(const Footprint& f, double margin) const { return detail::is_free(occ_, f, margin); }
    double side_v(bool left, double off) const { return left ? edge_l_ + off : edge_r_ - off; }
    void make_road();
    void add_sidewalks();
    void add_buildings(bool left);
    void add_building(bool left, double um, double len, double depth, double hgt, double v0, bool facade);
    void add_gap_fill(bool left, double u0, double u1, double back);
    void add_trees_and_poles();
    bool place(const ClassSpec& c, double u, double v, double heading, double dz, int labelled);
    void add_parked_rows(const ClassSpec& car, int* labelled_budget);
    void add_class(const ClassSpec& c);

    const SimProfile& p_;
    const SceneSpec& s_;
    lsf::Rng rng_;
    Scene scene_;
    std::vector<Footprint> occ_;
    double psi_ = 0, kappa_ = 0, lane_w_ = 3.5, edge_r_ = 0, edge_l_ = 0, park_ = 2.2, walk_r_ = 3, walk_l_ = 3;
    double kerb_ = 0.12, ju_ = 0, jw_ = 0;
    bool junction_ = false;
    std::vector<double> lane_v_, lane_dir_;
    VehicleShape vehicle_;
};

void UrbanBuilder::make_road() {
    psi_ = rng_.uniform(-0.12, 0.12);
    kappa_ = rng_.bernoulli(0.3) ? 0.0 : rng_.uniform(-s_.curvature_max, s_.curvature_max);
    lane_w_ = rng_.uniform(3.0, 3.7);
    int n_same = int(rng_.integer(1, 2)), n_opp = int(rng_.integer(1, 2));
    for (int k = 0; k < n_same; ++k) lane_v_.push_back(-k * lane_w_), lane_dir_.push_back(0);
    for (int k = 1; k <= n_opp; ++k) lane_v_.push_back(k * lane_w_), lane_dir_.push_back(kPi);
    edge_r_ = -(n_same - 0.5) * lane_w_;
    edge_l_ = (n_opp + 0.5) * lane_w_;
    park_ = rng_.uniform(2.0, 2.5);
    walk_r_ = rng_.uniform(2.0, 4.5);
    walk_l_ = rng_.uniform(2.0, 4.5);
    kerb_ = rng_.uniform(0.08, 0.16);
    junction_ = rng_.bernoulli(s_.junction_probability);
    ju_ = rng_.uniform(-35, 45);
    jw_ = rng_.uniform(4.5, 8.0);
}

// Raised sidewalks: 4 m slabs along the arc, top kerb_ above the ground, absent at the junction.
void UrbanBuilder::add_sidewalks() {
    double R = s_.label_max_range + 10;
    for (bool left : {false, true}) {
        double walk = left ? walk_l_ : walk_r_, vm = side_v(left, park_ + walk / 2);
        float refl = float(rng_.uniform(0.2, 0.35));
        for (double u = -R; u < R; u += 4.0) {
            double um = u + 2.0;
            if (in_junction(um, 2.0)) continue;
            double x, y;
            to_lidar(um, vm, &x, &y);
            double g = scene_.ground_z(x, y);
            add_box(&scene_, -1, refl, x, y, heading_at(um), -2.02, 2.02, -walk / 2, walk / 2, g - 0.3, g + kerb_);
        }
    }
}

void UrbanBuilder::add_buildings(bool left) {
    // Rows run 40 m beyond the labelled range so that the upper beams find facades far ahead.
    double R = s_.label_max_range + 40, back = park_ + (left ? walk_l_ : walk_r_);
    // Two rows: the street front with facades, and a plain back row 12-25 m behind it that
    // closes the front row's gaps for the upper beams, as the next block does in a city.
    for (int row = 0; row < 2; ++row) {
        double u = -R - rng_.uniform(0, 10), extra = row == 0 ? 0.0 : rng_.uniform(12, 25);
        while (u < R) {
            double len = rng_.uniform(8, 24), depth = rng_.uniform(8, 14), hgt = rng_.uniform(4, 20);
            double gap = rng_.bernoulli(0.3) ? rng_.uniform(6, 20) : rng_.uniform(0, 2);
            double setback = extra + rng_.uniform(0.0, 2.5), um = u + len / 2;
            if (row == 0 && gap > 4) add_gap_fill(left, u + len, u + len + gap, back);
            u += len + gap;
            if (in_junction(um, len / 2 + 1)) continue;
            add_building(left, um, len, depth, hgt, back + setback, row == 0);
        }
    }
}

// One building of the row: a box and, on the street front, its facade.
void UrbanBuilder::add_building(bool left, double um, double len, double depth, double hgt, double v0,
                                bool facade) {
    {
        double x, y, yaw = heading_at(um), sv = left ? 1 : -1;
        to_lidar(um, side_v(left, v0 + depth / 2), &x, &y);
        double zb = scene_.ground_z(x, y) - 0.5, top = zb + hgt + 0.5;
        Footprint f{x, y, len / 2, depth / 2, yaw, zb, top};
        if (!is_free(f, 0.3)) return;
        occ_.push_back(f);
        float wall = float(rng_.uniform(0.15, 0.6));
        add_box(&scene_, -1, wall, x, y, yaw, -len / 2, len / 2, -depth / 2, depth / 2, zb, top);
        if (!facade) return;
        // Facade toward the road (local -sv * y side): pilasters and one glass band per storey.
        double fy = -sv * depth / 2, step = rng_.uniform(3.0, 5.0);
        for (double px = -len / 2 + 0.2; px <= len / 2 - 0.2; px += step) {
            double y0 = sv > 0 ? fy - 0.25 : fy, y1 = sv > 0 ? fy : fy + 0.25;
            add_box(&scene_, -1, wall, x, y, yaw, px - 0.2, px + 0.2, y0, y1, zb, top);
        }
        for (double fl = zb + 0.5; fl + 2.4 < top; fl += 3.0) {
            double y0 = sv > 0 ? fy - 0.1 : fy, y1 = sv > 0 ? fy : fy + 0.1;
            Primitive& g = add_box(&scene_, -1, 0.1f, x, y, yaw, -len / 2 + 0.3, len / 2 - 0.3, y0, y1, fl + 0.9,
                                   fl + 2.3);
            g.drop = 0.6f;
        }
    }
}

// A building gap: a wall, a see-through fence or a hedge behind the sidewalk.
void UrbanBuilder::add_gap_fill(bool left, double u0, double u1, double back) {
    if (in_junction(0.5 * (u0 + u1), 0.5 * (u1 - u0) + 1)) return;
    double kind = rng_.uniform(), len = u1 - u0, um = 0.5 * (u0 + u1), x, y;
    double thick = kind < 0.33 ? 0.25 : kind < 0.66 ? 0.08 : rng_.uniform(0.6, 1.2);
    double hgt = kind < 0.33 ? rng_.uniform(0.8, 2.5) : kind < 0.66 ? rng_.uniform(1.2, 2.0) : rng_.uniform(0.8, 1.8);
    to_lidar(um, side_v(left, back + 0.2 + thick / 2), &x, &y);
    double zb = scene_.ground_z(x, y) - 0.2, yaw = heading_at(um);
    Footprint f{x, y, len / 2, thick / 2, yaw, zb, zb + hgt + 0.2};
    if (!is_free(f, 0.2)) return;
    occ_.push_back(f);
    Primitive& q = add_box(&scene_, -1, float(rng_.uniform(0.2, 0.5)), x, y, yaw, -len / 2, len / 2, -thick / 2,
                           thick / 2, zb, zb + hgt + 0.2);
    if (kind >= 0.33 && kind < 0.66) q.drop = 0.55f;                      // fence
    if (kind >= 0.66) q.drop = 0.25f, q.scatter = 0.5f, q.reflectivity = 0.3f;  // hedge
}

void UrbanBuilder::add_trees_and_poles() {
    double R = s_.label_max_range;
    int nt = int(rng_.integer(s_.trees[0], s_.trees[1])), np = int(rng_.integer(s_.poles[0], s_.poles[1]));
    for (int i = 0, tries = 0; i < nt + np && tries < 50 * (nt + np + 1); ++tries) {
        bool tree = i < nt, left = rng_.bernoulli(0.5);
        double u = rng_.uniform(-R, R), walk = left ? walk_l_ : walk_r_;
        double off = tree ? park_ + rng_.uniform(0.7, std::max(0.8, walk - 0.6)) : park_ + 0.35;
        if (in_junction(u, 1.0)) continue;
        double x, y;
        to_lidar(u, side_v(left, off), &x, &y);
        double g = scene_.ground_z(x, y) + kerb_;
        if (tree) {
            double rt = rng_.uniform(0.12, 0.3), trunk = rng_.uniform(2.2, 3.4), rc = rng_.uniform(1.3, 3.2);
            double top = trunk + rng_.uniform(2.0, 5.5);
            Footprint ft{x, y, rt, rt, 0, g - 0.2, g + trunk}, fc{x, y, rc, rc, 0, g + trunk, g + top};
            if (!is_free(ft, 0.3) || !is_free(fc, 0.1)) continue;
            occ_.push_back(ft), occ_.push_back(fc);
            add_cylinder(&scene_, -1, 0.35f, x, y, rt, g - 0.2, g + trunk);
            double mid = trunk + 0.65 * (top - trunk);
            float leaf = float(rng_.uniform(0.18, 0.35));
            for (auto [r, z0, z1] : {std::array<double, 3>{rc, trunk, mid}, std::array<double, 3>{0.65 * rc, mid, top}}) {
                Primitive& q = add_cylinder(&scene_, -1, leaf, x, y, r, g + z0, g + z1);
                q.drop = 0.3f, q.scatter = float(std::min(1.0, 0.4 * r));
            }
        } else {
            double r = rng_.uniform(0.08, 0.16), hgt = rng_.uniform(4, 9);
            Footprint f{x, y, r, r, 0, g - 0.2, g + hgt};
            if (!is_free(f, 0.3)) continue;
            occ_.push_back(f);
            add_cylinder(&scene_, -1, 0.6f, x, y, r, g - 0.2, g + hgt);
            if (rng_.bernoulli(0.6)) {  // lamp arm over the road
                double arm = rng_.uniform(1.0, 2.5), yaw = heading_at(u) + (left ? -kPi / 2 : kPi / 2);
                add_box(&scene_, -1, 0.5f, x, y, yaw, 0, arm, -0.06, 0.06, g + hgt - 0.15, g + hgt);
            }
        }
        ++i;
    }
}

// One object of class c at road coordinates (u, v), heading relative to the road, bottom dz
// above the ground; labelled = 1 / 0 demands the labelled FOV or not, -1 takes either.
bool UrbanBuilder::place(const ClassSpec& c, double u, double v, double heading, double dz, int labelled) {
    double l, w, h;
    if (c.name == "Car" && s_.vehicle_model == "parametric") {
        vehicle_ = sample_vehicle(s_, c, rng_);
        l = vehicle_.l, w = vehicle_.w, h = vehicle_.h;
    } else {
        l = std::max(0.3, rng_.normal(c.length[0], c.length[1]));
        w = std::max(0.2, rng_.normal(c.width[0], c.width[1]));
        h = std::max(0.5, rng_.normal(c.height[0], c.height[1]));
    }
    double x, y;
    to_lidar(u, v, &x, &y);
    double range = std::hypot(x, y);
    bool fov = in_label_fov(x, y);
    if (range > s_.label_max_range || range < 3.0 || (labelled >= 0 && fov != bool(labelled))) return false;
    double yaw = std::remainder(heading + heading_at(u), 2 * kPi), zb = scene_.ground_z(x, y) + dz;
    Footprint f{x, y, l / 2, w / 2, yaw, zb, zb + h};
    SceneObject o{c.name, Box3D{x, y, zb + h / 2, l, w, h, yaw}, fov};
    return detail::add_object_if_free(&scene_, &occ_, f, o, s_, vehicle_, rng_);
}

// Parked rows: each side is filled car after car (gaps of 0.5-2.5 m, empty stretches between
// runs) until the labelled budget of parked cars is used.
void UrbanBuilder::add_parked_rows(const ClassSpec& car, int* budget) {
    double R = s_.label_max_range;
    bool first = rng_.bernoulli(0.5);
    for (int side = 0; side < 2; ++side) {
        bool left = side == 0 ? first : !first;
        double fill = rng_.uniform(0.4, 0.95), u = -R + rng_.uniform(0, 8);
        while (u < R && *budget > 0) {
            if (!rng_.bernoulli(fill) || in_junction(u, 3.0)) {
                u += rng_.uniform(4, 12);
                continue;
            }
            double heading = (left ? kPi : 0) + rng_.normal(0, 0.04) + (rng_.bernoulli(0.1) ? kPi : 0);
            double v = side_v(left, park_ / 2 + rng_.normal(0, 0.1));
            size_t before = scene_.objects.size();
            if (place(car, u, v, heading, 0.0, -1) && scene_.objects.back().labelled) --*budget;
            u += (scene_.objects.size() > before ? scene_.objects.back().box.l : 4.0) + rng_.uniform(0.5, 2.5);
        }
    }
}

void UrbanBuilder::add_class(const ClassSpec& c) {
    int n = int(rng_.integer(c.count[0], c.count[1]));
    double fov = s_.label_fov_deg[1] - s_.label_fov_deg[0];
    int m = fov < 360.0 - 1e-9 ? int(std::lround(n * std::min(2.0, (360.0 - fov) / fov))) : 0;
    double R = s_.label_max_range;
    if (c.name == "Car") {
        int budget = int(std::lround(n * s_.parked_fraction));
        n -= budget;
        add_parked_rows(c, &budget);
    }
    for (int pass = 0; pass < 2; ++pass) {
        int want = pass == 0 ? n : m;
        for (int i = 0, tries = 0; i < want && tries < 200 * (want + 1); ++tries) {
            double u = rng_.uniform(-R, R), v = 0, heading = 0, dz = 0;
            if (c.name == "Car") {
                if (junction_ && rng_.bernoulli(0.3)) {  // traffic on the cross street
                    double side = rng_.bernoulli(0.5) ? 1 : -1, a = rng_.bernoulli(0.5) ? 1 : -1;
                    v = side > 0 ? edge_l_ + rng_.uniform(2, R) : edge_r_ - rng_.uniform(2, R);
                    u = ju_ + a * lane_w_ / 2 + rng_.normal(0, 0.2);
                    heading = a * kPi / 2 + rng_.normal(0, 0.05);
                } else {
                    size_t k = size_t(rng_.integer(0, int64_t(lane_v_.size()) - 1));
                    v = lane_v_[k] + rng_.normal(0, 0.25);
                    heading = lane_dir_[k] + rng_.normal(0, 0.04);
                }
            } else if (c.name == "Pedestrian") {
                if (rng_.bernoulli(0.75)) {
                    bool left = rng_.bernoulli(0.5);
                    v = side_v(left, park_ + rng_.uniform(0.3, (left ? walk_l_ : walk_r_) - 0.3));
                    heading = rng_.uniform(-kPi, kPi);
                    dz = in_junction(u, 0.0) ? 0.0 : kerb_;
                } else {
                    v = edge_r_ + rng_.uniform(0, edge_l_ - edge_r_);
                    heading = (rng_.bernoulli(0.5) ? kPi / 2 : -kPi / 2) + rng_.normal(0, 0.3);
                }
            } else {
                bool left = rng_.bernoulli(0.5);
                v = side_v(left, -0.7);
                heading = (left ? kPi : 0) + rng_.normal(0, 0.1);
            }
            i += place(c, u, v, heading, dz, pass == 0 ? 1 : 0);
        }
    }
}

Scene UrbanBuilder::build() {
    double s = s_.slope_deg_max * kPi / 180.0;
    scene_.ground_a = std::tan(rng_.uniform(-s, s));
    scene_.ground_b = std::tan(rng_.uniform(-s, s));
    scene_.ground_c = -p_.sensor.mount_height;
    scene_.ground_reflectivity = float(rng_.uniform(0.12, 0.3));
    make_road();
    occ_.push_back(Footprint{0, 0, 2.6, 1.2, 0, -100, 100});  // the ego vehicle
    // The ego vehicle's own roof and bonnet below the sensor: it shadows the lowest beams toward
    // the rear and sides as in real scans; its returns are always discarded (drop = 1).
    // Low enough that the lowest beam still passes beside it (no beam is ever empty).
    double ego_top = -std::max(0.42, 0.9 * std::tan(-beam_elevations(p_.sensor).back()));
    add_box(&scene_, -1, 0.3f, 0, 0, 0, -1.9, 1.0, -0.75, 0.75, scene_.ground_c + 0.3, ego_top).drop = 1.0f;
    add_sidewalks();
    add_buildings(false);
    add_buildings(true);
    add_trees_and_poles();
    std::vector<ClassSpec> classes = s_.classes.empty() ? default_classes() : s_.classes;
    for (const ClassSpec& c : classes) add_class(c);
    return std::move(scene_);
}

}  // namespace

Scene generate_urban_scene(const SimProfile& profile, uint64_t seed) { return UrbanBuilder(profile, seed).build(); }

}  // namespace lsf::sim
