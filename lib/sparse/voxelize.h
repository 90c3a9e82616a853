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
#include "lib/sparse/grid_info.h"

namespace lsf::sparse {

// No defaults: a detector's comes from its config (detectors' voxel_config).
struct VoxelConfig {
    GridInfo grid;                  // range, voxel size and grid (x, y, z); index math in f32
    int max_points_per_voxel = 0;   // MAX_POINTS_PER_VOXEL
    int max_voxels_train = 0;       // MAX_NUMBER_OF_VOXELS
    int max_voxels_test = 0;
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
