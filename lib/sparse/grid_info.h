// GridInfo: the voxel grid and BEV map of a detector, made once from the config (detectors/config
// grid_info) and passed to every stage that needs it: the voxeliser (range, voxel size, grid), the
// 3-D backbone (sparse shape), the anchor generator (BEV map size), the ROI grid pool (BEV pixel
// size in metres). OpenPCDet derives the same numbers separately in DataProcessor (grid_size =
// round((max - min) / voxel_size)), AnchorGenerator (grid_size[:2] // feature_map_stride) and the
// ROI heads (voxel_size * downsample_ratio).
#pragma once
#include <array>
#include <cstdint>

#include "lib/sparse/kernel_map.h"

namespace lsf::sparse {

struct GridInfo {
    std::array<double, 6> point_cloud_range{};  // x0 y0 z0 x1 y1 z1 (m)
    std::array<double, 3> voxel_size{};         // x y z (m)
    std::array<int32_t, 3> grid_size{};         // x y z voxels = round((max - min) / voxel_size)
    int bev_stride = 0;                         // voxels per pixel of the BEV map the heads read
    std::array<int32_t, 2> bev_size{};          // that map (x = W, y = H) = grid_size / bev_stride (floor)

    double bev_pixel_x() const { return voxel_size[0] * bev_stride; }  // metres per BEV pixel
    double bev_pixel_y() const { return voxel_size[1] * bev_stride; }
    // The 3-D backbone's input shape (z, y, x) = (grid z + 1, grid y, grid x), as OpenPCDet's
    // sparse_shape = grid_size[::-1] + [1, 0, 0].
    Int3 sparse_shape() const { return {grid_size[2] + 1, grid_size[1], grid_size[0]}; }
};

// (max - min) / voxel_size on each axis, unrounded (x, y, z). Checks voxel > 0 and min < max.
std::array<double, 3> grid_cells_exact(const std::array<double, 6>& point_cloud_range,
                                       const std::array<double, 3>& voxel_size);

// The grid of a range and voxel size with a BEV stride >= 1. Throws lsf::Error for a non-positive
// voxel, an empty range or a grid that does not fit int32. A voxel size that does not divide the
// range is rounded as OpenPCDet does; config validation refuses it first.
GridInfo make_grid_info(const std::array<double, 6>& point_cloud_range, const std::array<double, 3>& voxel_size,
                        int bev_stride);

}  // namespace lsf::sparse
