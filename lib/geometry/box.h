// 3D boxes and the KITTI calibration: the shared vocabulary of I/O, geometry, the simulator,
// the evaluation and the detectors. Conventions follow OpenPCDet (docs/geometry.md):
//   LiDAR box (x, y, z, l, w, h, yaw): centre in the LiDAR frame (x forward, y left, z up),
//     l along the heading, yaw about +z, 0 = facing +x.
//   Camera box (KITTI label): dimensions h, w, l; location = bottom centre in the rectified
//     camera frame (x right, y down, z forward); rotation_y about the camera y axis.
// Conversions, corners, points-in-box and IoU live in lib/geometry/*.h.
#pragma once
#include <array>

namespace lsf {

struct Box3D {
    double x = 0, y = 0, z = 0;  // centre, metres, LiDAR frame
    double l = 0, w = 0, h = 0;  // size along heading, across, up
    double yaw = 0;              // radians about +z
};

struct CameraBox {
    double h = 0, w = 0, l = 0;  // KITTI order of the label file
    double x = 0, y = 0, z = 0;  // bottom centre, rectified camera frame
    double ry = 0;               // rotation about camera y
};

// One frame's calibration, as in KITTI calib/NNNNNN.txt (row-major).
struct Calib {
    std::array<double, 12> P2{};              // 3x4 camera projection (rectified -> image)
    std::array<double, 9> R0_rect{};          // 3x3 rectification
    std::array<double, 12> Tr_velo_to_cam{};  // 3x4 LiDAR -> reference camera
};

}  // namespace lsf
