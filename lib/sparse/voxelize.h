// Voxelisation and MeanVFE (OpenPCDet datasets/processor/data_processor.py transform_points_to_voxels
// with spconv's Point2VoxelCPU, and models/backbones_3d/vfe/mean_vfe.py; docs/detectors.md).
// Points are taken in their given order: voxel index = floor((p - min) / voxel_size), points outside
// the grid are dropped, the first max_points_per_voxel points of a voxel are kept and voxels are
// created first-come up to the cap (train and test caps differ). Shuffle the points with a seeded
// RNG beforehand to mirror OpenPCDet's shuffle_points; with the same order the output is identical.
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include "lib/sparse/coord_hash.h"

namespace lsf::sparse {

struct VoxelConfig {
    std::array<float, 6> point_cloud_range{0.f, -40.f, -3.f, 70.4f, 40.f, 1.f};  // x0 y0 z0 x1 y1 z1
    std::array<float, 3> voxel_size{0.05f, 0.05f, 0.1f};                          // x y z
    int max_points_per_voxel = 5;
    int max_voxels_train = 16000;
    int max_voxels_test = 40000;
    // Grid (x, y, z) = round((max - min) / voxel_size), as OpenPCDet's grid_size.
    std::array<int32_t, 3> grid_size() const;
};

struct Voxels {
    int64_t num_voxels = 0;          // M
    int max_points = 0;              // P
    int num_features = 0;            // C (point features, e.g. x y z intensity)
    std::vector<float> points;       // (M, P, C) f32, unused slots zero
    std::vector<int32_t> num_points; // (M) points kept per voxel, 1..P
    std::vector<int32_t> coords;     // (M, 3) i32 (z, y, x), in creation order
};

// points (n, c) f32 row-major, c >= 3 (x, y, z first). training selects max_voxels_train.
Voxels voxelize(const float* points, int64_t n, int c, const VoxelConfig& cfg, bool training);

// MeanVFE: features (M, C) = sum of a voxel's points / max(count, 1).
void mean_vfe(const Voxels& v, float* features);

// Stack several frames' voxels into one batch: features (sum M, C) and coords (sum M, 4) (b, z, y, x).
void batch_voxels(const std::vector<const Voxels*>& frames, std::vector<float>* features,
                  std::vector<int32_t>* coords);

}  // namespace lsf::sparse
