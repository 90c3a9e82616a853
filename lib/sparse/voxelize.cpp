// Voxelisation + MeanVFE (see voxelize.h). Voxel indices are computed in parallel; the first-come
// assignment is one serial pass in point order (that order defines the result), using the
// coordinate hash for the voxel lookup.
#include "lib/sparse/voxelize.h"

#include <cmath>
#include <cstring>

#include "lib/core/check.h"

namespace lsf::sparse {

Voxels voxelize(const float* points, int64_t n, int c, const VoxelConfig& cfg, bool training) {
    LSF_CHECK(c >= 3, "voxelize: points need >= 3 features (x, y, z), got %d", c);
    LSF_CHECK(cfg.max_points_per_voxel >= 1, "MAX_POINTS_PER_VOXEL must be >= 1");
    const int64_t max_voxels = training ? cfg.max_voxels_train : cfg.max_voxels_test;
    LSF_CHECK(max_voxels >= 0, "MAX_NUMBER_OF_VOXELS must be >= 0");
    const std::array<int32_t, 3>& g = cfg.grid.grid_size;
    LSF_CHECK(g[0] >= 1 && g[1] >= 1 && g[2] >= 1, "voxelize: empty grid %d x %d x %d (make_grid_info)", g[0], g[1],
              g[2]);
    float lo[3], vs[3];  // the voxel index is computed in f32, as spconv's Point2VoxelCPU
    for (int a = 0; a < 3; ++a) lo[a] = float(cfg.grid.point_cloud_range[size_t(a)]);
    for (int a = 0; a < 3; ++a) vs[a] = float(cfg.grid.voxel_size[size_t(a)]);
    const GridShape shape{1, g[2], g[1], g[0]};
    // Linear voxel key per point, -1 when outside the grid (spconv: c < 0 || c >= grid).
    std::vector<int64_t> key(static_cast<size_t>(n));
#pragma omp parallel for schedule(static) if (n > 16384)
    for (int64_t i = 0; i < n; ++i) {
        const float* p = points + i * c;
        int32_t q[3];
        bool ok = true;
        for (int a = 0; a < 3; ++a) {
            float f = std::floor((p[a] - lo[a]) / vs[a]);
            ok &= f >= 0.f && f < float(g[a]);  // NaN fails both
            q[a] = ok ? int32_t(f) : 0;
        }
        key[size_t(i)] = ok ? shape.key(0, q[2], q[1], q[0]) : -1;
    }
    Voxels v;
    v.max_points = cfg.max_points_per_voxel;
    v.num_features = c;
    const int P = v.max_points;
    CoordHash hash(std::min<int64_t>(n, max_voxels));
    for (int64_t i = 0; i < n; ++i) {
        const int64_t k = key[size_t(i)];
        if (k < 0) continue;
        int32_t id = hash.find(k);
        if (id < 0) {
            if (v.num_voxels >= max_voxels) continue;  // cap reached: later new voxels are dropped
            id = int32_t(v.num_voxels++);
            hash.set_slot_value(hash.insert_slot(k), id);
            v.num_points.push_back(0);
            v.points.resize(size_t(v.num_voxels) * P * c, 0.f);
            int32_t bzyx[4];
            shape.decode(k, bzyx);
            v.coords.insert(v.coords.end(), bzyx + 1, bzyx + 4);
        }
        int32_t& np = v.num_points[size_t(id)];
        if (np >= P) continue;
        std::memcpy(&v.points[(size_t(id) * P + size_t(np)) * c], points + i * c, sizeof(float) * size_t(c));
        ++np;
    }
    return v;
}

void mean_vfe(const Voxels& v, float* features) {
    const int P = v.max_points, C = v.num_features;
#pragma omp parallel for schedule(static) if (v.num_voxels > 8192)
    for (int64_t m = 0; m < v.num_voxels; ++m) {
        const int np = v.num_points[size_t(m)];
        const float inv = 1.f / float(np > 1 ? np : 1);
        for (int ch = 0; ch < C; ++ch) {
            float s = 0.f;
            for (int p = 0; p < P; ++p) s += v.points[(size_t(m) * P + p) * C + ch];
            features[m * C + ch] = s * inv;
        }
    }
}

void batch_voxels(const std::vector<const Voxels*>& frames, std::vector<float>* features,
                  std::vector<int32_t>* coords) {
    features->clear();
    coords->clear();
    int C = frames.empty() ? 0 : frames[0]->num_features;
    for (size_t b = 0; b < frames.size(); ++b) {
        const Voxels& v = *frames[b];
        LSF_CHECK(v.num_features == C, "batch_voxels: frame %zu has %d features, frame 0 has %d", b,
                  v.num_features, C);
        size_t off = features->size();
        features->resize(off + size_t(v.num_voxels) * C);
        mean_vfe(v, features->data() + off);
        for (int64_t m = 0; m < v.num_voxels; ++m) {
            coords->push_back(int32_t(b));
            coords->insert(coords->end(), &v.coords[size_t(m) * 3], &v.coords[size_t(m) * 3] + 3);
        }
    }
}

}  // namespace lsf::sparse
