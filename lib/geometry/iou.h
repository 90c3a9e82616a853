// Rotated-rectangle intersection by convex polygon clipping, BEV and 3D IoU of boxes, the
// axis-aligned "nearest BEV" IoU of OpenPCDet's target assigner, and batched IoU matrices.
// Follows OpenPCDet pcdet/ops/iou3d_nms (boxes_iou_bev, boxes_iou3d: overlap / max(union, 1e-6))
// and box_utils.boxes3d_nearest_bev_iou; the KITTI devkit's groundBoxOverlap / box3DOverlap
// (docs/eval.md) use the same area, see lib/eval/kitti_eval.h for the camera frame.
// Everything is double; matrices are OpenMP-parallel over rows and thread-count independent.
#pragma once
#include <vector>

#include "lib/geometry/box.h"

namespace lsf {

// A rectangle in a plane: centre, extent along its own axis u = (cos a, sin a) and across it
// (v = (-sin a, cos a)). Corners: c ± (len/2) u ± (wid/2) v. Negative sizes are taken by magnitude.
struct RotRect {
    double cx = 0, cy = 0, len = 0, wid = 0, angle = 0;
};

// Intersection area of two rotated rectangles (Sutherland-Hodgman clipping of one convex
// quadrilateral by the other). Exact fast path when both are axis-aligned (angles multiples of
// pi/2 within 1e-12). Touching edges and zero sizes give 0.
double rect_intersection_area(const RotRect& a, const RotRect& b);
// Area of a simple polygon given as n (x, y) vertices in order (shoelace; signed: CCW > 0).
double polygon_area(const double* xy, int n);

// The BEV rectangle of a LiDAR box: (x, y, l, w, yaw).
inline RotRect bev_rect(const Box3D& b) { return {b.x, b.y, b.l, b.w, b.yaw}; }

// OpenPCDet boxes_iou_bev / boxes_iou3d for single pairs (LiDAR frame, z = centre):
// iou = overlap / max(union, 1e-6).
double iou_bev(const Box3D& a, const Box3D& b);
double iou_3d(const Box3D& a, const Box3D& b);
// Axis-aligned fast path used for anchor assignment (OpenPCDet boxes3d_nearest_bev_iou): each box
// becomes axis-aligned, with l and w swapped when |limit_period(yaw, 0.5, pi)| >= pi/4.
double iou_bev_nearest(const Box3D& a, const Box3D& b);

enum class IouKind { kBev, k3d, kBevNearest };
// Row-major (a.size(), b.size()) IoU matrix. Parallel over rows; each entry is computed
// independently, so the result does not depend on the thread count.
std::vector<double> iou_matrix(const std::vector<Box3D>& a, const std::vector<Box3D>& b,
                               IouKind kind);

}  // namespace lsf
