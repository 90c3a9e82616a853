// Random object rotation (object_rotation.h).
#include "lib/augment/object_rotation.h"

#include <cmath>

#include "lib/augment/object_scaling.h"
#include "lib/core/check.h"
#include "lib/geometry/iou.h"
#include "lib/geometry/transforms.h"

namespace lsf::augment {

int random_object_rotation(const ObjectRotationConfig& cfg, Rng& rng, AugFrame* f) {
    LSF_CHECK(cfg.prob >= 0 && cfg.prob <= 1 && cfg.range[0] <= cfg.range[1] && cfg.tries >= 1,
              "object rotation: bad prob %g, range [%g, %g] or tries %d", cfg.prob, cfg.range[0], cfg.range[1],
              cfg.tries);
    PointCloud& pc = f->points;
    const int64_t n = pc.size();
    // The box of each point before any rotation (first containing box, -1 = background).
    const std::vector<int32_t> owner = points_in_boxes(pc.data.data(), size_t(n), size_t(pc.dim), f->boxes);
    std::vector<uint8_t> keep(size_t(n), 1);
    int turned = 0;
    for (size_t j = 0; j < f->boxes.size(); ++j) {
        const bool chosen = rng.bernoulli(cfg.prob);
        if (!chosen || !box_selected(cfg.classes, f->names[j])) continue;
        const Box3D b = f->boxes[j];
        double r = 0;
        bool ok = false;
        for (int t = 0; t < cfg.tries && !ok; ++t) {
            r = rng.uniform(cfg.range[0], cfg.range[1]);
            Box3D c = b;
            c.yaw += r;
            ok = true;
            for (size_t k = 0; k < f->boxes.size() && ok; ++k)
                if (k != j && iou_bev(c, f->boxes[k]) > 0) ok = false;
        }
        if (!ok) continue;
        const double c = std::cos(r), s = std::sin(r);
        for (int64_t i = 0; i < n; ++i) {
            if (owner[size_t(i)] != int32_t(j)) continue;
            float* p = pc.point(i);
            const double dx = p[0] - b.x, dy = p[1] - b.y;
            p[0] = float(b.x + dx * c - dy * s);
            p[1] = float(b.y + dx * s + dy * c);
        }
        Box3D& nb = f->boxes[j];
        nb.yaw = limit_period(b.yaw + r, 0.5, 2 * M_PI);
        drop_background_in_box(pc, owner, nb, &keep);
        ++turned;
    }
    filter_points(&pc, keep);
    return turned;
}

}  // namespace lsf::augment
