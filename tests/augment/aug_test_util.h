// A hand-made scene for the augmentation tests: cars on a grid, each with points strictly inside
// its box (a 0.9-scaled box), ground and clutter points outside all boxes, and a 5th column
// holding each point's original index so tests can follow points through an augmentation.
#pragma once
#include <cmath>

#include "lib/augment/aug_frame.h"
#include "lib/core/rng.h"
#include "lib/geometry/transforms.h"

namespace lsf::augment::testing_util {

inline AugFrame make_scene(uint64_t seed, int cars = 6, int pts_per_car = 200, int background = 3000) {
    Rng rng(seed);
    AugFrame f;
    f.points.dim = 5;
    for (int c = 0; c < cars; ++c) {
        Box3D b{8.0 + 9.0 * (c % 3), -6.0 + 12.0 * (c / 3), -1.73 + 0.78, 4.2, 1.8, 1.56, rng.uniform(-3.1, 3.1)};
        f.boxes.push_back(b);
        f.names.push_back(c == 5 ? "Pedestrian" : "Car");
        for (int k = 0; k < pts_per_car; ++k) {
            double lx = rng.uniform(-0.45, 0.45) * b.l, ly = rng.uniform(-0.45, 0.45) * b.w;
            double z = b.z + rng.uniform(-0.45, 0.45) * b.h;
            double x = b.x + lx * std::cos(b.yaw) - ly * std::sin(b.yaw),
                   y = b.y + lx * std::sin(b.yaw) + ly * std::cos(b.yaw);
            float id = float(f.points.size());
            f.points.data.insert(f.points.data.end(), {float(x), float(y), float(z), float(rng.uniform()), id});
        }
    }
    while (f.points.size() < cars * pts_per_car + background) {
        double x = rng.uniform(-40, 40), y = rng.uniform(-40, 40),
               z = rng.bernoulli(0.7) ? -1.73 : rng.uniform(-1.7, 3);
        bool inside = false;
        for (const Box3D& b : f.boxes) {
            Box3D big = b;
            big.l += 1;
            big.w += 1;
            big.h += 1;
            inside |= point_in_box(big, x, y, z);
        }
        if (inside) continue;
        float id = float(f.points.size());
        f.points.data.insert(f.points.data.end(), {float(x), float(y), float(z), float(rng.uniform()), id});
    }
    for (int64_t i = 0; i < f.points.size(); ++i) f.points.ring.push_back(uint8_t(i % 64));
    return f;
}

// Index of the box holding each point (by its id column, ids < n_ids), -1 for background or gone.
inline std::vector<int> owners_by_id(const AugFrame& f, size_t n_ids = 0) {
    std::vector<int> o(n_ids ? n_ids : size_t(f.points.size()), -1);
    for (int64_t i = 0; i < f.points.size(); ++i)
        for (size_t j = 0; j < f.boxes.size(); ++j)
            if (point_in_box(f.boxes[j], f.points.point(i)[0], f.points.point(i)[1], f.points.point(i)[2]))
                if (size_t(f.points.point(i)[4]) < o.size()) o[size_t(f.points.point(i)[4])] = int(j);
    return o;
}

}  // namespace lsf::augment::testing_util
