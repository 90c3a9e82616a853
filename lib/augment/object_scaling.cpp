// ROS (object_scaling.h). Scaling about the bottom centre of a yaw-only box is, in the LiDAR
// frame, p' = c + s (p - c) for x, y and z' = z_bottom + s (z - z_bottom): no rotation needed.
#include "lib/augment/object_scaling.h"

#include <algorithm>
#include <cmath>

#include "lib/core/check.h"
#include "lib/geometry/iou.h"
#include "lib/geometry/transforms.h"

namespace lsf::augment {

bool box_selected(const std::vector<std::string>& classes, const std::string& name) {
    return classes.empty() || std::find(classes.begin(), classes.end(), name) != classes.end();
}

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
        if (!box_selected(cfg.classes, f->names[j])) continue;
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
        if (s > 1) drop_background_in_box(pc, owner, nb, &keep);
        ++scaled;
    }
    filter_points(&pc, keep);
    return scaled;
}

int normalize_object_size(const ObjectSizeConfig& cfg, AugFrame* f) {
    PointCloud& pc = f->points;
    const int64_t n = pc.size();
    const std::array<double, 3>& r = cfg.size_res;
    const bool grows = r[0] > 0 || r[1] > 0 || r[2] > 0;
    std::vector<uint8_t> keep(size_t(n), 1), box_kept(f->boxes.size(), 1);
    int resized = 0;
    for (size_t j = 0; j < f->boxes.size(); ++j) {
        if (!box_selected(cfg.classes, f->names[j])) continue;
        Box3D& b = f->boxes[j];
        const double l = b.l + r[0], w = b.w + r[1], h = b.h + r[2];
        if (l <= 0 || w <= 0 || h <= 0) {
            box_kept[j] = 0;
            continue;
        }
        // Points inside box j now (earlier boxes may have moved points; ST3D recounts per box too).
        const std::vector<int32_t> in = points_in_boxes(pc.data.data(), size_t(n), size_t(pc.dim), {b});
        const double c = std::cos(b.yaw), s = std::sin(b.yaw), zb = b.z - b.h / 2;
        const double sl = l / b.l, sw = w / b.w, sh = h / b.h;
        for (int64_t i = 0; i < n; ++i) {
            if (in[size_t(i)] != 0 || !keep[size_t(i)]) continue;
            float* p = pc.point(i);
            const double dx = p[0] - b.x, dy = p[1] - b.y;
            const double u = (dx * c + dy * s) * sl, v = (-dx * s + dy * c) * sw;
            p[0] = float(b.x + u * c - v * s);
            p[1] = float(b.y + u * s + v * c);
            p[2] = float(zb + (p[2] - zb) * sh);
        }
        b.l = l;
        b.w = w;
        b.h = h;
        b.z = zb + h / 2;
        if (grows)
            for (int64_t i = 0; i < n; ++i)
                if (in[size_t(i)] != 0 && keep[size_t(i)] &&
                    point_in_box(b, pc.point(i)[0], pc.point(i)[1], pc.point(i)[2]))
                    keep[size_t(i)] = 0;
        ++resized;
    }
    filter_points(&pc, keep);
    filter_boxes(f, box_kept);
    return resized;
}

}  // namespace lsf::augment
