// Frame transforms between the LiDAR frame, the rectified camera frame and the image (KITTI),
// box conversions, box corners and points-in-box. Follows OpenPCDet pcdet/utils/box_utils.py
// (boxes3d_kitti_camera_to_lidar, boxes3d_lidar_to_kitti_camera, boxes_to_corners_3d,
// boxes3d_kitti_camera_to_imageboxes), pcdet/utils/calibration_kitti.py and
// pcdet/ops/roiaware_pool3d (points_in_boxes_cpu). Conventions: docs/geometry.md.
// All functions are pure; the batched one is OpenMP-parallel and thread-count independent.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "lib/geometry/box.h"

namespace lsf {

using Vec3 = std::array<double, 3>;
using Corners = std::array<Vec3, 8>;

// ---- points ----
// X_rect = R0_rect · Tr_velo_to_cam · [x, y, z, 1]^T.
Vec3 lidar_to_rect(const Vec3& p_lidar, const Calib& calib);
// Exact inverse of lidar_to_rect ((R0 · Tr) is inverted as a 3x4 affine map).
Vec3 rect_to_lidar(const Vec3& p_rect, const Calib& calib);
// P2 projection: returns {u, v, depth} with (u, v) = (u'/w', v'/w') and depth = w' - P2[2][3]
// (= Z_rect for KITTI's P2, whose third row is [0 0 1 t]); as OpenPCDet rect_to_img.
// Points behind the camera (depth <= 0) still get a (meaningless) (u, v): callers check depth.
Vec3 rect_to_image(const Vec3& p_rect, const Calib& calib);

// ---- boxes ----
// KITTI camera label -> LiDAR box: centre = rect_to_lidar(bottom centre), z += h/2,
// (l, w, h) = (l, w, h), yaw = -(ry + pi/2). The yaw is not wrapped (OpenPCDet does not wrap).
Box3D camera_to_lidar(const CameraBox& cam, const Calib& calib);
// LiDAR box -> KITTI camera box: z -= h/2, lidar_to_rect, ry = -yaw - pi/2 (not wrapped).
// camera_to_lidar(lidar_to_camera(b)) == b up to rounding.
CameraBox lidar_to_camera(const Box3D& box, const Calib& calib);
// KITTI observation angle of a LiDAR box: alpha = -atan2(-y, x) + ry, ry = -yaw - pi/2
// (OpenPCDet generate_prediction_dicts; not wrapped).
double observation_alpha(const Box3D& box);
// Wrap an angle into [-period*offset, period*(1-offset)), as OpenPCDet common_utils.limit_period.
double limit_period(double angle, double offset = 0.5, double period = 6.283185307179586);

// The 8 corners of a LiDAR box, OpenPCDet order (boxes_to_corners_3d):
//     7 -------- 4          0..3 bottom (z - h/2), 4..7 top (z + h/2);
//    /|         /|          0 = (+l/2, +w/2), 1 = (+l/2, -w/2), 2 = (-l/2, -w/2),
//   6 -------- 5 .          3 = (-l/2, +w/2) in the box frame (x along the heading),
//   | |        | |          rotated by yaw about +z, then translated to the centre.
//   . 3 -------- 0
//   |/         |/
//   2 -------- 1
Corners box_corners(const Box3D& box);
// The 8 corners of a KITTI camera box in the rectified camera frame (OpenPCDet
// boxes3d_to_corners3d_kitti_camera, bottom_center=True): x = ±l/2, y in {0, -h}, z = ±w/2,
// rotated by ry about camera y, translated to the bottom centre. Order: 0..3 bottom, 4..7 top.
Corners camera_box_corners(const CameraBox& box);

// True when (x, y, z) is inside the box: |z - cz| <= h/2 and, in the box frame,
// -l/2 < local_x < l/2 and -w/2 < local_y < w/2 (OpenPCDet check_pt_in_box3d: z inclusive,
// x/y strict).
bool point_in_box(const Box3D& box, double x, double y, double z);
// For each of the n points (xyz at xyz[i*stride + 0..2], stride >= 3 floats), the index of the
// first box containing it, or -1. OpenMP over points; the result does not depend on threads.
std::vector<int32_t> points_in_boxes(const float* xyz, size_t n, size_t stride,
                                     const std::vector<Box3D>& boxes);
// For each box, how many of the n points (same layout) lie inside it; a point inside two boxes
// counts for both.
std::vector<int> count_points_in_boxes(const float* xyz, size_t n, size_t stride, const std::vector<Box3D>& boxes);

// The 2-D image box {left, top, right, bottom} of a camera box: project its 8 corners with P2
// and take min/max (OpenPCDet boxes3d_kitti_camera_to_imageboxes). When image_w and image_h
// are > 0 the result is clipped to [0, image_w-1] x [0, image_h-1] as OpenPCDet does with an
// image shape; with 0 (default) it is not clipped. Like OpenPCDet, corners behind the camera
// are projected as they are (no near-plane clipping): such boxes are only meaningful for
// objects in front of the camera, which is what the KITTI evaluation expects.
std::array<double, 4> project_to_image_box(const CameraBox& box, const Calib& calib,
                                           int image_w = 0, int image_h = 0);

}  // namespace lsf
