// ROS (object_scaling.h). Scaling about the bottom centre of a yaw-only box is, in the LiDAR
// frame, p' = c + s (p - c) for x, y and z' = z_bottom + s (z - z_bottom): no rotation needed.
#include "lib/augment/object_scaling.h"

#include "lib/core/check.h"
#include "lib/geometry/iou.h"
#include "lib/geometry/transforms.h"

namespace lsf::augment {

int random_object_scaling(const ObjectScalingConfig& cfg, Rng& rng, AugFrame* f) {
    LSF_CHECK(cfg.range[0] > 0 && cfg.range[0] <= cfg.range[1] && cfg.tries >= 1,
              "object scaling: bad range [%g, %g] or tries %d", cfg.range[0], cfg.range[1], cfg.tries);
    PointCloud& pc = f->points;
    const int64_t n = pc.size();
    // The box of each point before any scaling (first containing box, -1 = background).
    std::vector<int32_t> owner = points_in_boxes(pc.data.data(), size_t(n), size_t(pc.dim), f->boxes);
    std::vector<uint8_t> keep(size_t(n), 1);
    int scaled = 0;
    for (size_t j = 0; j < f->boxes.size(); ++j) {
        const Box3D b = f->boxes[j];
        double s = 0;
        bool ok = false;
        for (int t = 0; t < cfg.tries && !ok; ++t) {
            s = rng.uniform(cfg.range[0], cfg.range[1]);
            Box3D c = b;
            c.l *= s;
            c.w *= s;
            c.h *= s;
            ok = true;
            for (size_t k = 0; k < f->boxes.size() && ok; ++k)
                if (k != j && iou_bev(c, f->boxes[k]) > 0) ok = false;
        }
        if (!ok) continue;
        const double zb = b.z - b.h / 2;
        for (int64_t i = 0; i < n; ++i) {
            if (owner[size_t(i)] != int32_t(j)) continue;
            float* p = pc.point(i);
            p[0] = float(b.x + s * (p[0] - b.x));
            p[1] = float(b.y + s * (p[1] - b.y));
            p[2] = float(zb + s * (p[2] - zb));
        }
        Box3D& nb = f->boxes[j];
        nb.l *= s;
        nb.w *= s;
        nb.h *= s;
        nb.z = zb + nb.h / 2;
        if (s > 1)
            for (int64_t i = 0; i < n; ++i)
                if (owner[size_t(i)] < 0 && point_in_box(nb, pc.point(i)[0], pc.point(i)[1], pc.point(i)[2]))
                    keep[size_t(i)] = 0;
        ++scaled;
    }
    filter_points(&pc, keep);
    return scaled;
}

}  // namespace lsf::augment
