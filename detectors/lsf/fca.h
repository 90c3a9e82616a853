// FCA, feature content alignment (LSF paper, arXiv 2502.02322, Sec. IV-B; docs/method.md, FCA): the
// distance between the teacher's and the student's BEV features inside the shared ROIs.
//   roi_pooled (paper, project default): sum over ROIs of the Frobenius norm of the difference of
//     the 7 x 7 ROI-pooled features, / (B * R) (R = 128 shared ROIs per frame).
//   roi_mask (3DOD-LSF graph_loss): per-pixel channel L2 of the full BEV maps, weighted by the
//     area-normalised axis-aligned footprints of the ROIs (SECONDHead.get_rois_masks), / (B * R).
// Both are composites of lib/ops, so autograd gives the gradient; the teacher side is constant.
#pragma once
#include <vector>

#include "detectors/roi_heads/roi_grid_pool.h"
#include "lib/core/tensor.h"

namespace lsf::det {

// sqrt(s) for s >= 0 whose gradient is 0 (not 0 * inf = NaN) where s is 0: the value is
// sqrt(max(s, tiny)) * [s >= tiny], tiny = 1e-30 (f32) / 1e-300 (f64). Used for ||x|| =
// safe_sqrt(sum x^2), so d||x||/dx = x/||x|| for x != 0 and exactly 0 at x = 0.
Tensor safe_sqrt(const Tensor& s);

// pooled_t, pooled_s (B * R, C, G, G) (or any (B * R, ...)), same shape and dtype, frame-major;
// pooled_t is treated as a constant (detached). Returns the scalar
//   sum_n ||pooled_s[n] - pooled_t[n]||_F / (B * R).
Tensor fca_roi_pooled(const Tensor& pooled_t, const Tensor& pooled_s, int64_t batch);

// The footprint weights M (B, H, W) of the shared ROIs (double, row-major): for ROI n of frame b,
// x1 = (cx - dx/2 - x0) / grid.bev_pixel_x(), x2 = (cx + dx/2 - x0) / (...) with x0 = POINT_CLOUD_RANGE[0],
// y1, y2 likewise (float32 arithmetic, as the reference), heading ignored; pixel (row j, column i) is
// inside iff x1 <= i <= x2 and y1 <= j <= y2; M += inside / max(pixels inside the map, 1).
// All R rows of every frame are used (shared ROIs are always full: count[b] == R is checked).
std::vector<double> fca_roi_footprints(const Rois& rois, const sparse::GridInfo& grid, int64_t height,
                                       int64_t width);

// bev_t, bev_s (B, C, H, W), same shape and dtype; bev_t constant. Returns the scalar
//   sum_{b,y,x} ||bev_s[b,:,y,x] - bev_t[b,:,y,x]||_2 * M[b,y,x] / (B * R).
Tensor fca_roi_mask(const Tensor& bev_t, const Tensor& bev_s, const Rois& rois, const sparse::GridInfo& grid);

}  // namespace lsf::det
