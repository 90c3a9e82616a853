// Random label frames and a jittering fake detector (see synthetic.h).
#include "lib/eval/synthetic.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace lsf::eval {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kFocal = 721.5, kCu = 609.6, kCv = 172.9;  // KITTI-like P2

double wrap(double a) { return a - std::floor(a / (2 * kPi) + 0.5) * 2 * kPi; }

// Pinhole 2-D box of a camera box from its 8 corners (no lens, no clipping).
std::array<double, 4> pinhole_box(const CameraBox& b) {
    double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
    const double c = std::cos(b.ry), s = std::sin(b.ry);
    for (int k = 0; k < 8; ++k) {
        const double dl = (k & 1 ? 0.5 : -0.5) * b.l, dw = (k & 2 ? 0.5 : -0.5) * b.w;
        const double x = b.x + dl * c + dw * s, z = std::max(0.5, b.z - dl * s + dw * c);
        const double y = b.y - (k & 4 ? b.h : 0.0);
        const double u = kFocal * x / z + kCu, v = kFocal * y / z + kCv;
        x0 = std::min(x0, u), x1 = std::max(x1, u), y0 = std::min(y0, v), y1 = std::max(y1, v);
    }
    return {x0, y0, x1, y1};
}

double alpha_of(const CameraBox& b) { return wrap(b.ry - std::atan2(b.x, b.z)); }

}  // namespace

std::vector<KittiObject> jitter_detections(const std::vector<KittiObject>& labels,
                                           const JitterParams& p, uint64_t seed, uint64_t frame) {
    std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + frame);
    std::normal_distribution<double> n01(0, 1);
    std::uniform_real_distribution<double> u01(0, 1);
    std::vector<KittiObject> out;
    std::vector<const KittiObject*> real;
    for (const KittiObject& g : labels)
        if (g.type != "DontCare") real.push_back(&g);
    for (const KittiObject* g : real) {
        if (u01(rng) < p.miss_rate) continue;
        KittiObject d = *g;
        d.truncated = -1;
        d.occluded = -1;
        const double depth_scale = 1 + std::max(0.0, g->box.z) / 40;
        d.box.x += p.sigma_xz * depth_scale * n01(rng);
        d.box.z += p.sigma_xz * depth_scale * n01(rng);
        d.box.y += p.sigma_y * n01(rng);
        d.box.l *= std::exp(p.sigma_size * n01(rng));
        d.box.w *= std::exp(p.sigma_size * n01(rng));
        d.box.h *= std::exp(p.sigma_size * n01(rng));
        d.box.ry = wrap(d.box.ry + p.sigma_yaw * n01(rng) + (u01(rng) < p.flip_rate ? kPi : 0.0));
        d.alpha = wrap(g->alpha + (d.box.ry - g->box.ry));
        for (double& v : d.bbox) v += p.sigma_px * n01(rng);
        // Score: high for accurate, near, unoccluded boxes; noisy.
        const double err = std::hypot(d.box.x - g->box.x, d.box.z - g->box.z) / std::max(0.5, g->box.l);
        const double s = 0.95 - 1.5 * err - 0.08 * std::max(0, g->occluded) - 0.004 * g->box.z +
                         0.08 * n01(rng);
        d.score = std::clamp(s, 0.1, 0.999);
        d.has_score = true;
        out.push_back(d);
    }
    std::poisson_distribution<int> nfp(p.fp_per_frame);
    const int k = real.empty() ? 0 : nfp(rng);
    for (int i = 0; i < k; ++i) {
        // A false positive: a copy of a random object moved 3-12 m sideways / in depth.
        KittiObject d = *real[std::min(real.size() - 1, size_t(u01(rng) * real.size()))];
        d.truncated = -1;
        d.occluded = -1;
        d.box.x += (u01(rng) < 0.5 ? -1 : 1) * (3 + 9 * u01(rng));
        d.box.z = std::max(2.0, d.box.z + 6 * n01(rng));
        d.box.ry = wrap(2 * kPi * u01(rng));
        d.bbox = pinhole_box(d.box);
        for (int c = 0; c < 4; ++c) d.bbox[c] = std::clamp(d.bbox[c], 0.0, c % 2 ? 374.0 : 1241.0);
        d.alpha = alpha_of(d.box);
        d.score = std::clamp(0.1 + 0.35 * u01(rng) * u01(rng), 0.1, 0.999);
        d.has_score = true;
        out.push_back(d);
    }
    return out;
}

std::vector<KittiObject> random_label_frame(uint64_t seed, uint64_t frame) {
    std::mt19937_64 rng(seed * 0xD1B54A32D192ED03ull + frame + 1);
    std::uniform_real_distribution<double> u01(0, 1);
    std::poisson_distribution<int> count(7.0);
    std::vector<KittiObject> out;
    const int n = count(rng);
    for (int i = 0; i < n; ++i) {
        KittiObject o;
        const double r = u01(rng);
        o.type = r < 0.6    ? "Car"
                 : r < 0.75 ? "Pedestrian"
                 : r < 0.85 ? "Cyclist"
                 : r < 0.93 ? "Van"
                            : "Truck";
        if (o.type == "Car") o.box = {1.5, 1.6, 3.9, 0, 0, 0, 0};
        else if (o.type == "Pedestrian") o.box = {1.75, 0.65, 0.85, 0, 0, 0, 0};
        else if (o.type == "Cyclist") o.box = {1.75, 0.6, 1.75, 0, 0, 0, 0};
        else if (o.type == "Van") o.box = {2.2, 1.9, 5.0, 0, 0, 0, 0};
        else o.box = {3.3, 2.5, 10.0, 0, 0, 0, 0};
        o.box.h *= 0.9 + 0.2 * u01(rng);
        o.box.w *= 0.9 + 0.2 * u01(rng);
        o.box.l *= 0.9 + 0.2 * u01(rng);
        o.box.z = 4 + 66 * u01(rng);
        o.box.x = (u01(rng) - 0.5) * o.box.z * 1.4;
        o.box.y = 1.65 + 0.2 * (u01(rng) - 0.5);
        o.box.ry = wrap(2 * kPi * u01(rng));
        o.bbox = pinhole_box(o.box);
        o.alpha = alpha_of(o.box);
        const double x0 = o.bbox[0], x1 = o.bbox[2];
        o.bbox[0] = std::clamp(o.bbox[0], 0.0, 1241.0);
        o.bbox[2] = std::clamp(o.bbox[2], 0.0, 1241.0);
        o.bbox[1] = std::clamp(o.bbox[1], 0.0, 374.0);
        o.bbox[3] = std::clamp(o.bbox[3], 0.0, 374.0);
        if (o.bbox[2] - o.bbox[0] < 2) continue;  // outside the image
        o.truncated = std::round(100 * (1 - (o.bbox[2] - o.bbox[0]) / (x1 - x0))) / 100;
        o.occluded = std::min(3, int(u01(rng) * 3.3));
        out.push_back(o);
    }
    if (u01(rng) < 0.5) {
        KittiObject dc;
        dc.type = "DontCare";
        dc.truncated = -1;
        dc.occluded = -1;
        dc.alpha = -10;
        const double x = 1100 * u01(rng), y = 150 + 30 * u01(rng);
        dc.bbox = {x, y, x + 20 + 60 * u01(rng), y + 10 + 30 * u01(rng)};
        dc.box = {-1, -1, -1, -1000, -1000, -1000, -10};
        out.push_back(dc);
    }
    return out;
}

}  // namespace lsf::eval
