// Footprint overlap test, labelled field of view, primitive constructors and object placement
// shared by the scene generators (scene_build.h).
#include "lib/sim/scene_build.h"

#include <algorithm>

namespace lsf::sim::detail {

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

bool is_free(const std::vector<Footprint>& occupied, const Footprint& f, double margin) {
    for (const Footprint& o : occupied)
        if (rects_overlap(f, o, margin)) return false;
    return true;
}

bool in_label_fov(const SceneSpec& spec, double x, double y) {
    const auto& f = spec.label_fov_deg;
    if (f[1] - f[0] >= 360.0 - 1e-9) return true;
    double az = std::atan2(y, x) * 180.0 / kPi;
    for (double off : {-360.0, 0.0, 360.0})
        if (az + off >= f[0] && az + off <= f[1]) return true;
    return false;
}

Primitive& add_box(Scene* s, int obj, float refl, double cx, double cy, double yaw, double lx0, double lx1,
                   double ly0, double ly1, double z0, double z1) {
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
    s->prims.push_back(q);
    return s->prims.back();
}

Primitive& add_cylinder(Scene* s, int obj, float refl, double cx, double cy, double r, double z0, double z1) {
    Primitive q;
    q.kind = Primitive::kCylinder;
    q.object = obj;
    q.reflectivity = refl;
    q.cx = cx;
    q.cy = cy;
    q.radius = r;
    q.z0 = z0;
    q.z1 = z1;
    s->prims.push_back(q);
    return s->prims.back();
}

// The box-model solids of one object, all inside its box (local frame: x along the heading):
// car = body + cabin + wheels, pedestrian = legs + torso + head, cyclist = bike + rider.
void add_object_shape(Scene* scene, int obj, lsf::Rng& rng_) {
    const SceneObject o = scene->objects[size_t(obj)];
    const Box3D& b = o.box;
    double l = b.l, w = b.w, h = b.h, zb = b.z - h / 2, yaw = b.yaw;
    auto local = [&](double lx, double ly, double* x, double* y) {
        *x = b.x + lx * std::cos(yaw) - ly * std::sin(yaw);
        *y = b.y + lx * std::sin(yaw) + ly * std::cos(yaw);
    };
    if (o.type == "Car") {
        float paint = float(rng_.uniform(0.15, 0.9));
        add_box(scene, obj, paint, b.x, b.y, yaw, -l / 2, l / 2, -w / 2, w / 2, zb + 0.15 * h, zb + 0.6 * h);
        // The cabin sits toward the rear as on real cars (trunk 0-22 % of the length, hood 25-38 %):
        // front and back differ, which is what a direction classifier learns from.
        double c0 = -l / 2 + rng_.uniform(0.0, 0.22) * l, c1 = l / 2 - rng_.uniform(0.25, 0.38) * l;
        add_box(scene, obj, 0.1f, b.x, b.y, yaw, c0, c1, -0.44 * w, 0.44 * w, zb + 0.6 * h, zb + h);
        double wl = std::min(0.7, 0.18 * l), ww = 0.2 * w;
        for (double sx : {-1.0, 1.0})
            for (double sy : {-1.0, 1.0}) {
                double mx = sx * 0.32 * l, my = sy * (w / 2 - ww / 2);
                add_box(scene, obj, 0.05f, b.x, b.y, yaw, mx - wl / 2, mx + wl / 2, my - ww / 2, my + ww / 2, zb,
                        zb + 0.2 * h);
            }
    } else if (o.type == "Pedestrian") {
        float cloth = float(rng_.uniform(0.2, 0.6));
        for (double s : {-1.0, 1.0}) {  // legs, one forward, one back
            double mx = s * rng_.uniform(0.0, 0.15) * l, my = s * 0.22 * w;
            add_box(scene, obj, cloth, b.x, b.y, yaw, mx - 0.17 * l, mx + 0.17 * l, my - 0.14 * w, my + 0.14 * w, zb,
                    zb + 0.47 * h);
        }
        add_box(scene, obj, cloth, b.x, b.y, yaw, -0.2 * l, 0.2 * l, -0.45 * w, 0.45 * w, zb + 0.47 * h, zb + 0.85 * h);
        double hx, hy;
        local(0, 0, &hx, &hy);
        add_cylinder(scene, obj, 0.3f, hx, hy, std::min(0.11, 0.2 * w), zb + 0.85 * h, zb + h);
    } else {
        float paint = float(rng_.uniform(0.3, 0.8));
        add_box(scene, obj, paint, b.x, b.y, yaw, -l / 2, l / 2, -0.06, 0.06, zb, zb + 0.55 * h);  // bike
        add_box(scene, obj, 0.4f, b.x, b.y, yaw, -0.05 * l, 0.15 * l, -0.35 * w, 0.35 * w, zb + 0.25 * h,
                zb + 0.55 * h);  // legs
        add_box(scene, obj, 0.4f, b.x, b.y, yaw, -0.15 * l, 0.12 * l, -0.45 * w, 0.45 * w, zb + 0.55 * h,
                zb + 0.88 * h);  // torso
        double hx, hy;
        local(0.0, 0, &hx, &hy);
        add_cylinder(scene, obj, 0.3f, hx, hy, std::min(0.11, 0.2 * w), zb + 0.88 * h, zb + h);
    }
}

bool add_object_if_free(Scene* scene, std::vector<Footprint>* occupied, const Footprint& f, const SceneObject& o,
                        const SceneSpec& spec, const VehicleShape& vehicle, lsf::Rng& rng) {
    if (!is_free(*occupied, f, 0.3)) return false;
    occupied->push_back(f);
    scene->objects.push_back(o);
    const int obj = int(scene->objects.size()) - 1;
    if (o.type == "Car" && spec.vehicle_model == "parametric")
        add_vehicle(scene, obj, o.box, vehicle, spec.glass_dropout);
    else
        add_object_shape(scene, obj, rng);
    return true;
}

}  // namespace lsf::sim::detail
