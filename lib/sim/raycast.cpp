// Ray caster of raycast.h: sector index construction and the analytic intersections.
#include "lib/sim/raycast.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lsf::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kEps = 1e-9;

// Clips [*t0, *t1] by the slab lo <= o + t d <= hi; returns false when empty. *axis_hit is set
// when the slab raises the entry point.
inline bool clip_slab(double o, double d, double lo, double hi, double* t0, double* t1, bool* axis_hit) {
    if (std::fabs(d) < 1e-12) return o >= lo && o <= hi;
    double ta = (lo - o) / d, tb = (hi - o) / d;
    if (ta > tb) std::swap(ta, tb);
    *axis_hit = false;
    if (ta > *t0) {
        *t0 = ta;
        *axis_hit = true;
    }
    if (tb < *t1) *t1 = tb;
    return *t0 <= *t1;
}
}  // namespace

RayCaster::RayCaster(const Scene& scene, int n_sectors) : scene_(scene), n_sectors_(n_sectors) {
    const size_t n = scene.prims.size();
    cull_.resize(n);
    std::vector<std::vector<int32_t>> all(static_cast<size_t>(n_sectors)), obj(static_cast<size_t>(n_sectors));
    for (size_t i = 0; i < n; ++i) {
        const Primitive& q = scene.prims[i];
        double dist = std::hypot(q.cx, q.cy), rho_min, rho_max, half_az;
        if (q.kind == Primitive::kBox) {
            double px = -(q.cx * q.cos_yaw + q.cy * q.sin_yaw), py = q.cx * q.sin_yaw - q.cy * q.cos_yaw;
            rho_min = std::hypot(std::max(std::fabs(px) - q.hx, 0.0), std::max(std::fabs(py) - q.hy, 0.0));
            rho_max = dist + std::hypot(q.hx, q.hy);
            half_az = 0;
            double ac = std::atan2(q.cy, q.cx);
            for (double sx : {-1.0, 1.0})
                for (double sy : {-1.0, 1.0}) {
                    double x = q.cx + sx * q.hx * q.cos_yaw - sy * q.hy * q.sin_yaw;
                    double y = q.cy + sx * q.hx * q.sin_yaw + sy * q.hy * q.cos_yaw;
                    half_az = std::max(half_az, std::fabs(std::remainder(std::atan2(y, x) - ac, 2 * kPi)));
                }
        } else {
            rho_min = std::max(dist - q.radius, 0.0);
            rho_max = dist + q.radius;
            half_az = dist > q.radius ? std::asin(q.radius / dist) : kPi;
        }
        Cull& c = cull_[i];
        c.rho_min = rho_min;
        if (rho_min <= 1e-6) {  // the origin is above/below the footprint: no elevation or azimuth cull
            c.tan_lo = -kInf;
            c.tan_hi = kInf;
            half_az = kPi;
        } else {
            c.tan_hi = q.z1 / (q.z1 > 0 ? rho_min : rho_max);
            c.tan_lo = q.z0 / (q.z0 < 0 ? rho_min : rho_max);
        }
        double ac = std::atan2(q.cy, q.cx);
        half_az += 1e-6;
        int s0 = sector_of(ac - half_az), span = int(std::ceil(2 * half_az / (2 * kPi) * n_sectors)) + 1;
        span = std::min(span, n_sectors);
        for (int k = 0; k <= span && k < n_sectors; ++k) {
            int s = (s0 + k) % n_sectors;
            all[size_t(s)].push_back(int32_t(i));
            if (q.object >= 0) obj[size_t(s)].push_back(int32_t(i));
        }
    }
    auto flatten = [&](std::vector<std::vector<int32_t>>& lists, std::vector<int64_t>* begin,
                       std::vector<int32_t>* flat) {
        begin->assign(size_t(n_sectors) + 1, 0);
        for (int s = 0; s < n_sectors; ++s) {
            auto& l = lists[size_t(s)];
            std::stable_sort(l.begin(), l.end(),
                             [&](int32_t a, int32_t b) { return cull_[a].rho_min < cull_[b].rho_min; });
            (*begin)[size_t(s) + 1] = (*begin)[size_t(s)] + int64_t(l.size());
            flat->insert(flat->end(), l.begin(), l.end());
        }
    };
    flatten(all, &all_begin_, &all_);
    flatten(obj, &obj_begin_, &obj_);
}

int RayCaster::sector_of(double azimuth) const {
    double a = std::remainder(azimuth, 2 * kPi);  // [-pi, pi]
    int s = int(std::floor((a + kPi) / (2 * kPi) * n_sectors_));
    return std::min(std::max(s, 0), n_sectors_ - 1);
}

Ray RayCaster::make_ray(double azimuth, double elevation) const {
    Ray r;
    double ce = std::cos(elevation);
    r.dx = ce * std::cos(azimuth);
    r.dy = ce * std::sin(azimuth);
    r.dz = std::sin(elevation);
    r.tan_el = std::tan(elevation);
    r.sector = sector_of(azimuth);
    return r;
}

bool RayCaster::intersect(int32_t i, const Ray& r, double* t, double* cos_inc) const {
    const Primitive& q = scene_.prims[size_t(i)];
    double t0 = kEps, t1 = kInf;
    bool hz = false;
    if (q.kind == Primitive::kBox) {
        double ox = -(q.cx * q.cos_yaw + q.cy * q.sin_yaw), oy = q.cx * q.sin_yaw - q.cy * q.cos_yaw;
        double lx = r.dx * q.cos_yaw + r.dy * q.sin_yaw, ly = -r.dx * q.sin_yaw + r.dy * q.cos_yaw;
        bool hx = false, hy = false;
        if (!clip_slab(ox, lx, -q.hx, q.hx, &t0, &t1, &hx)) return false;
        if (!clip_slab(oy, ly, -q.hy, q.hy, &t0, &t1, &hy)) return false;
        if (!clip_slab(0.0, r.dz, q.z0, q.z1, &t0, &t1, &hz)) return false;
        if (t0 <= kEps) return false;  // origin inside the solid
        *t = t0;
        *cos_inc = hz ? std::fabs(r.dz) : hy ? std::fabs(ly) : std::fabs(lx);
        return true;
    }
    double a = r.dx * r.dx + r.dy * r.dy, b = -2 * (r.dx * q.cx + r.dy * q.cy);
    double c = q.cx * q.cx + q.cy * q.cy - q.radius * q.radius;
    bool side = false;
    if (a < 1e-12) {
        if (c > 0) return false;
    } else {
        double disc = b * b - 4 * a * c;
        if (disc < 0) return false;
        double sq = std::sqrt(disc);
        double ta = (-b - sq) / (2 * a), tb = (-b + sq) / (2 * a);
        if (ta > t0) {
            t0 = ta;
            side = true;
        }
        t1 = std::min(t1, tb);
        if (t0 > t1) return false;
    }
    if (!clip_slab(0.0, r.dz, q.z0, q.z1, &t0, &t1, &hz)) return false;
    if (t0 <= kEps) return false;
    *t = t0;
    if (hz || !side) {
        *cos_inc = std::fabs(r.dz);
    } else {
        double nx = (t0 * r.dx - q.cx) / q.radius, ny = (t0 * r.dy - q.cy) / q.radius;
        *cos_inc = std::fabs(nx * r.dx + ny * r.dy);
    }
    return true;
}

RayHit RayCaster::cast(const Ray& r, double t_max, double ground_dz) const {
    RayHit hit;
    double best = t_max;
    double den = r.dz - scene_.ground_a * r.dx - scene_.ground_b * r.dy, off = scene_.ground_c + ground_dz;
    if (den < -1e-12 && off < 0) {
        double tg = off / den;
        if (tg <= best) {
            best = tg;
            hit.t = tg;
            hit.prim = -1;
            double nn = std::sqrt(scene_.ground_a * scene_.ground_a + scene_.ground_b * scene_.ground_b + 1);
            hit.cos_incidence = std::fabs(den) / nn;
        }
    }
    double horiz = std::sqrt(r.dx * r.dx + r.dy * r.dy);
    for (int64_t k = all_begin_[size_t(r.sector)], e = all_begin_[size_t(r.sector) + 1]; k < e; ++k) {
        int32_t i = all_[size_t(k)];
        const Cull& c = cull_[size_t(i)];
        if (c.rho_min > best * horiz) break;  // sorted by rho_min: nothing further can be closer
        if (r.tan_el < c.tan_lo || r.tan_el > c.tan_hi) continue;
        double t, ci;
        if (intersect(i, r, &t, &ci) && t < best) {
            best = t;
            hit.t = t;
            hit.prim = i;
            hit.cos_incidence = ci;
        }
    }
    return hit;
}

void RayCaster::crossed_objects(const Ray& r, double t_max, std::vector<int32_t>* out) const {
    out->clear();
    double horiz = std::sqrt(r.dx * r.dx + r.dy * r.dy);
    for (int64_t k = obj_begin_[size_t(r.sector)], e = obj_begin_[size_t(r.sector) + 1]; k < e; ++k) {
        int32_t i = obj_[size_t(k)];
        const Cull& c = cull_[size_t(i)];
        if (c.rho_min > t_max * horiz) break;
        if (r.tan_el < c.tan_lo || r.tan_el > c.tan_hi) continue;
        int32_t o = scene_.prims[size_t(i)].object;
        if (std::find(out->begin(), out->end(), o) != out->end()) continue;  // already crossed
        double t, ci;
        if (intersect(i, r, &t, &ci) && t <= t_max) out->push_back(o);
    }
    std::sort(out->begin(), out->end());
    out->erase(std::unique(out->begin(), out->end()), out->end());
}

}  // namespace lsf::sim
