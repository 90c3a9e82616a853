// Parametric vehicle bodies (vehicle.h). Local frame: x forward along the heading, y left,
// z up from the box bottom. Proportions per type follow common body styles (bonnet ~ 0.25-0.3 of
// the length on sedans, almost none on vans).
#include "lib/sim/vehicle.h"

#include <algorithm>
#include <cmath>

#include "lib/sim/scene_build.h"

namespace lsf::sim {

const char* vehicle_type_name(VehicleType t) {
    switch (t) {
        case VehicleType::kSedan: return "sedan";
        case VehicleType::kHatchback: return "hatchback";
        case VehicleType::kSuv: return "suv";
        default: return "van";
    }
}

VehicleShape sample_vehicle(const SceneSpec& spec, const ClassSpec& car, lsf::Rng& rng) {
    double total = 0;
    for (double m : spec.vehicle_mix) total += m;
    double pick = rng.uniform(0.0, total);
    int t = 0;
    for (double acc = spec.vehicle_mix[0]; t < 3 && pick >= acc; acc += spec.vehicle_mix[size_t(++t)]) {
    }
    static const double kScale[4][3] = {{1.0, 1.0, 1.0}, {0.92, 0.99, 1.0}, {1.07, 1.06, 1.14}, {1.18, 1.08, 1.32}};
    VehicleShape v;
    v.type = VehicleType(t);
    v.l = std::max(2.5, rng.normal(car.length[0], car.length[1]) * kScale[t][0]);
    v.w = std::max(1.3, rng.normal(car.width[0], car.width[1]) * kScale[t][1]);
    v.h = std::max(1.1, rng.normal(car.height[0], car.height[1]) * kScale[t][2]);
    switch (v.type) {
        case VehicleType::kSedan:
            v.hood = rng.uniform(0.25, 0.31), v.tail = rng.uniform(0.17, 0.24), v.belt = rng.uniform(0.5, 0.57);
            v.rake_front = rng.uniform(0.22, 0.32), v.rake_rear = rng.uniform(0.15, 0.25);
            break;
        case VehicleType::kHatchback:
            v.hood = rng.uniform(0.24, 0.3), v.tail = rng.uniform(0.03, 0.06), v.belt = rng.uniform(0.52, 0.58);
            v.rake_front = rng.uniform(0.2, 0.3), v.rake_rear = rng.uniform(0.06, 0.12);
            break;
        case VehicleType::kSuv:
            v.hood = rng.uniform(0.22, 0.27), v.tail = rng.uniform(0.02, 0.05), v.belt = rng.uniform(0.55, 0.6);
            v.rake_front = rng.uniform(0.15, 0.25), v.rake_rear = rng.uniform(0.03, 0.08);
            break;
        default:
            v.hood = rng.uniform(0.08, 0.15), v.tail = rng.uniform(0.01, 0.03), v.belt = rng.uniform(0.45, 0.52);
            v.rake_front = rng.uniform(0.12, 0.2), v.rake_rear = rng.uniform(0.02, 0.05);
    }
    v.wheel_r = std::min(0.3 * v.h * v.belt / 0.55, rng.uniform(0.29, 0.36) * (v.type >= VehicleType::kSuv ? 1.08 : 1.0));
    v.paint = float(rng.uniform(0.15, 0.9));
    return v;
}

void add_vehicle(Scene* scene, int obj, const Box3D& b, const VehicleShape& v, double glass_dropout) {
    using detail::add_box;
    const double l = b.l, w = b.w, h = b.h, zb = b.z - h / 2, yaw = b.yaw;
    const double L = l / 2, W = w / 2, r = v.wheel_r;
    const double z_belt = zb + v.belt * h, z_roof = zb + h - 0.07, z_skirt = zb + 1.5 * r;
    const float paint = v.paint, glass = 0.08f, tyre = 0.06f;
    auto box = [&](float refl, double x0, double x1, double y0, double y1, double z0, double z1) -> Primitive& {
        return add_box(scene, obj, refl, b.x, b.y, yaw, x0, x1, y0, y1, z0, z1);
    };
    // Skirt between the wheels (inset so that the tyres stand proud), then the main body with
    // rounded plan corners (three boxes sampling a quarter circle at 0, 45 and 90 deg), then a
    // narrower shoulder band that rounds the body's top edge.
    box(paint, -L + 0.15, L - 0.15, -W + 0.07, W - 0.07, zb + 0.16, z_skirt);
    const double rc = std::min(0.35, 0.22 * w), z_sh = z_belt - std::min(0.1, 0.3 * (z_belt - z_skirt));
    const double s45 = rc * (1 - std::sqrt(0.5));
    box(paint, -L, L, -W + rc, W - rc, z_skirt, z_sh);
    box(paint, -L + s45, L - s45, -W + s45, W - s45, z_skirt, z_sh);
    box(paint, -L + rc, L - rc, -W, W, z_skirt, z_sh);
    box(paint, -L + 0.12, L - 0.18, -W + 0.05, W - 0.05, z_sh, z_belt);
    // Greenhouse: three glass steps between the bonnet and the boot, each raked inwards.
    const double c0 = -L + v.tail * l, c1 = L - v.hood * l, wc = 0.86 * W, g = (z_roof - z_belt) / 3;
    for (int k = 0; k < 3; ++k) {
        double x0 = c0 + k * v.rake_rear, x1 = c1 - k * v.rake_front, y = wc - 0.05 * k;
        Primitive& q = box(glass, x0, std::max(x0 + 0.2, x1), -y, y, z_belt + k * g, z_belt + (k + 1) * g);
        q.drop = float(glass_dropout);
    }
    double rx0 = c0 + 2.5 * v.rake_rear, rx1 = std::max(rx0 + 0.3, c1 - 2.5 * v.rake_front);
    box(paint, rx0, rx1, -(wc - 0.12), wc - 0.12, z_roof, zb + h);  // roof
    double bp = 0.5 * (c0 + c1) - 0.1 * l;
    box(paint, bp - 0.06, bp + 0.06, -wc - 0.01, wc + 0.01, z_belt, z_roof);  // B-pillar
    // Wheels: an octagon-like profile of two boxes in each arch.
    double xf = L - std::max(r + 0.45, 0.18 * l), xr = -L + std::max(r + 0.5, 0.2 * l);
    for (double xc : {xf, xr})
        for (double sy : {-1.0, 1.0}) {
            double y0 = sy > 0 ? W - 0.22 : -W, y1 = sy > 0 ? W : -W + 0.22;
            box(tyre, xc - r, xc + r, y0, y1, zb + 0.3 * r, zb + 1.7 * r);
            box(tyre, xc - 0.7 * r, xc + 0.7 * r, y0, y1, zb, zb + 2 * r);
        }
}

}  // namespace lsf::sim
