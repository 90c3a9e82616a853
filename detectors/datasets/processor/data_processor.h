// DataProcessor (pcdet/datasets/processor/data_processor.py; docs/detectors.md) for one frame, in
// the configured order: mask_boxes_outside_length (drop GT with dx outside LENGTH_RANGE, training),
// mask_points_and_boxes_outside_range (points by x, y only; boxes kept when >= 1 corner is in
// range, training), shuffle_points (seeded), transform_points_to_voxels (lib/sparse voxelize).
#pragma once
#include <cstdint>
#include <vector>

#include "detectors/config/schema.h"
#include "detectors/dense_heads/target_assigner/axis_aligned_target_assigner.h"
#include "lib/core/rng.h"
#include "lib/sparse/voxelize.h"

namespace lsf::det {

struct FrameData {            // one frame through the data pipeline
    std::vector<float> points;  // (N, C) f32 row-major, x y z first, C = used features
    int num_point_features = 4;
    GtBoxes gt;                 // training targets (may be empty at test time)
    sparse::Voxels voxels;      // filled by transform_points_to_voxels
};

// The voxeliser settings of a config: its grid (grid_info(cfg), detectors/config/grid_info.h) and
// the caps of its transform_points_to_voxels entry.
sparse::VoxelConfig voxel_config(const DetectorConfig& cfg, const sparse::GridInfo& grid);

// Runs DATA_CONFIG.DATA_PROCESSOR over the frame; voxels = voxel_config(cfg, ...), made once by the
// caller. rng drives shuffle_points.
void process_frame(const DetectorConfig& cfg, const sparse::VoxelConfig& voxels, bool training, Rng& rng,
                   FrameData& f);

}  // namespace lsf::det
