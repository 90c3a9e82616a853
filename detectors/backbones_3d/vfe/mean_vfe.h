// MeanVFE (pcdet/models/backbones_3d/vfe/mean_vfe.py; docs/detectors.md): each voxel's feature is
// the mean of its points (sum / max(count, 1)); the frames of a batch are stacked with their batch
// index as coordinate 0. No parameters. The arithmetic is lib/sparse/voxelize.h (batch_voxels).
#pragma once
#include <vector>

#include "lib/core/tensor.h"
#include "lib/sparse/voxelize.h"
#include "nn/module.h"

namespace lsf::det {

struct VoxelFeatures {
    Tensor features;     // (M, C) f32, rows = voxels of all frames, frame by frame
    Tensor coords;       // (M, 4) i32 (b, z, y, x)
    int batch_size = 0;
};

class MeanVFE : public nn::Module {
public:
    explicit MeanVFE(int num_point_features) : nn::Module("MeanVFE"), num_point_features_(num_point_features) {}
    VoxelFeatures forward(const std::vector<const sparse::Voxels*>& frames) const;
    int num_point_features() const { return num_point_features_; }

private:
    int num_point_features_;
};

}  // namespace lsf::det
