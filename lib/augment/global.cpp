// Global augmentations (global.h). Rotation matches OpenPCDet rotate_points_along_z:
// x' = x cos t - y sin t, y' = x sin t + y cos t; heading += t.
#include "lib/augment/global.h"

#include <cmath>
#include <cstring>

#include "lib/core/check.h"
#include "lib/geometry/transforms.h"

namespace lsf::augment {

void filter_points(PointCloud* pc, const std::vector<uint8_t>& keep) {
    const int64_t n = pc->size();
    LSF_CHECK(int64_t(keep.size()) == n, "filter_points: %zu flags for %lld points", keep.size(), (long long)n);
    const size_t d = size_t(pc->dim);
    bool ring = pc->has_ring();
    int64_t j = 0;
    for (int64_t i = 0; i < n; ++i) {
        if (!keep[size_t(i)]) continue;
        if (j != i) {
            std::memmove(pc->data.data() + size_t(j) * d, pc->data.data() + size_t(i) * d, d * sizeof(float));
            if (ring) pc->ring[size_t(j)] = pc->ring[size_t(i)];
        }
        ++j;
    }
    pc->data.resize(size_t(j) * d);
    if (ring) pc->ring.resize(size_t(j));
}

void drop_background_in_box(const PointCloud& pc, const std::vector<int32_t>& owner, const Box3D& box,
                            std::vector<uint8_t>* keep) {
    for (int64_t i = 0; i < pc.size(); ++i)
        if (owner[size_t(i)] < 0 && point_in_box(box, pc.point(i)[0], pc.point(i)[1], pc.point(i)[2]))
            (*keep)[size_t(i)] = 0;
}

void filter_boxes(AugFrame* f, const std::vector<uint8_t>& keep) {
    LSF_CHECK(keep.size() == f->boxes.size() && f->names.size() == f->boxes.size(),
              "filter_boxes: %zu flags, %zu boxes, %zu names", keep.size(), f->boxes.size(), f->names.size());
    size_t j = 0;
    for (size_t i = 0; i < keep.size(); ++i) {
        if (!keep[i]) continue;
        f->boxes[j] = f->boxes[i];
        f->names[j] = f->names[i];
        ++j;
    }
    f->boxes.resize(j);
    f->names.resize(j);
}

GlobalParams draw_global(const GlobalAugConfig& cfg, Rng& rng) {
    LSF_CHECK(cfg.rotation[0] <= cfg.rotation[1] && cfg.scaling[0] <= cfg.scaling[1] && cfg.scaling[0] > 0,
              "global augmentation: bad ranges rotation [%g, %g], scaling [%g, %g]", cfg.rotation[0], cfg.rotation[1],
              cfg.scaling[0], cfg.scaling[1]);
    GlobalParams p;
    if (cfg.flip_x) p.flip_x = rng.bernoulli(0.5);
    if (cfg.flip_y) p.flip_y = rng.bernoulli(0.5);
    if (cfg.rotation[1] > cfg.rotation[0]) p.rotation = rng.uniform(cfg.rotation[0], cfg.rotation[1]);
    if (cfg.scaling[1] > cfg.scaling[0]) p.scale = rng.uniform(cfg.scaling[0], cfg.scaling[1]);
    return p;
}

void apply_global(const GlobalParams& p, PointCloud* pc) {
    const double c = std::cos(p.rotation), s = std::sin(p.rotation);
    for (int64_t i = 0; i < pc->size(); ++i) {
        float* q = pc->point(i);
        double x = q[0], y = q[1], z = q[2];
        if (p.flip_x) y = -y;
        if (p.flip_y) x = -x;
        double xr = x * c - y * s, yr = x * s + y * c;
        q[0] = float(xr * p.scale);
        q[1] = float(yr * p.scale);
        q[2] = float(z * p.scale);
    }
}

void apply_global(const GlobalParams& p, std::vector<Box3D>* boxes) {
    const double c = std::cos(p.rotation), s = std::sin(p.rotation);
    for (Box3D& b : *boxes) {
        if (p.flip_x) {
            b.y = -b.y;
            b.yaw = -b.yaw;
        }
        if (p.flip_y) {
            b.x = -b.x;
            b.yaw = -(b.yaw + M_PI);
        }
        double x = b.x * c - b.y * s, y = b.x * s + b.y * c;
        b.x = x * p.scale;
        b.y = y * p.scale;
        b.z *= p.scale;
        b.l *= p.scale;
        b.w *= p.scale;
        b.h *= p.scale;
        b.yaw = limit_period(b.yaw + p.rotation, 0.5, 2 * M_PI);
    }
}

void apply_global(const GlobalParams& p, AugFrame* f) {
    apply_global(p, &f->points);
    apply_global(p, &f->boxes);
}

}  // namespace lsf::augment
