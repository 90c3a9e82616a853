// grid_info(cfg): the one GridInfo (lib/sparse/grid_info.h) of a detector config, from
// DATA_CONFIG.POINT_CLOUD_RANGE, the transform_points_to_voxels VOXEL_SIZE and the model: BEV stride
// = VoxelBackBone8x's (y, x) stride x the 2-D backbone's factor (LAYER_STRIDES product up to level i
// / UPSAMPLE_STRIDES[i], the same for every level), as OpenPCDet's feature_map_stride and
// DOWNSAMPLE_RATIO must be. validate_config checks the geometry first (the voxel size divides the
// range, the BEV map fits in memory, every deblock reaches the anchors' map size) with the config keys.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "detectors/config/schema.h"
#include "lib/sparse/grid_info.h"

namespace lsf::det {

sparse::GridInfo grid_info(const DetectorConfig& cfg);

// The 2-D backbone's stride factor, or 0 with *why set when the levels disagree or a deblock's
// UPSAMPLE_STRIDES does not divide its level's stride.
int bev_backbone_factor(const BaseBEVBackboneConfig& b, std::string* why);

// The (x, y) size of each BaseBEVBackbone deblock output for an input map w x h (HeightCompression's):
// block i (ZeroPad2d(1), 3x3 conv of stride LAYER_STRIDES[i]) maps n to (n - 1) / s + 1, deblock i
// (ConvTranspose2d, kernel = stride = UPSAMPLE_STRIDES[i]) multiplies by it. Their concat needs them equal.
std::vector<std::array<int64_t, 2>> bev_deblock_sizes(const BaseBEVBackboneConfig& b, int64_t w, int64_t h);

}  // namespace lsf::det
