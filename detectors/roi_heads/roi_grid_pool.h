// BEV ROI grid pooling of SECOND-IoU (ST3D second_head.py roi_grid_pool; docs/detectors.md): for
// each ROI a GRID_SIZE x GRID_SIZE grid, sampled bilinearly (zeros outside) from the BEV map with
// affine_grid + grid_sample (align_corners True): x_pix = (x1 + x2)/2 + (x2 - x1)/2 (u cos a -
// v sin a), y_pix = (y1 + y2)/2 + (y2 - y1)/2 (u sin a + v cos a), u, v in linspace(-1, 1, G),
// x1/x2 = box x extent in BEV pixels (ST3D's quirk for rotated boxes kept). Differentiable into the
// map (lib/ops bilinear_sample); SECONDHead pools the detached map, the LSF feature alignment the
// student's own. Output layout (R, C, G, G), flattened c * G * G + row * G + col.
#pragma once
#include "detectors/roi_heads/roi_head_template.h"
#include "lib/core/tensor.h"
#include "lib/sparse/grid_info.h"

namespace lsf::det {

// grid: the BEV map's origin (POINT_CLOUD_RANGE x0, y0) and pixel size (bev_pixel_x / _y = voxel x
// BEV stride; the config's DOWNSAMPLE_RATIO is validated to equal the stride).
// features (B, C, H, W) f32 or f64; returns (B * R, C, G, G), frame-major; the gradient reaches
// features when it requires grad.
Tensor bev_roi_grid_pool(const Tensor& features, const Rois& rois, const sparse::GridInfo& grid, int grid_size);

// One sample point (pixel coordinates) of ROI box (x, y, z, dx, dy, dz, heading) at grid cell (i, j).
void roi_grid_point(const float* box, const sparse::GridInfo& grid, int grid_size, int i, int j, double* px,
                    double* py);

}  // namespace lsf::det
