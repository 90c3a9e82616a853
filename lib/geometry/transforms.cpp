// Frame transforms, box conversions, corners and points-in-box (see transforms.h).
// OpenPCDet pcdet/utils/box_utils.py, calibration_kitti.py, ops/roiaware_pool3d.
#include "lib/geometry/transforms.h"

#include <algorithm>
#include <cmath>

#include "lib/core/check.h"

namespace lsf {
namespace {

constexpr double kPi = 3.14159265358979323846;

// M = R0 (3x3) · Tr (3x4): the affine LiDAR -> rect map, row-major 3x4.
std::array<double, 12> velo_to_rect(const Calib& c) {
    std::array<double, 12> m{};
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 4; ++k) {
            double s = 0;
            for (int j = 0; j < 3; ++j) s += c.R0_rect[r * 3 + j] * c.Tr_velo_to_cam[j * 4 + k];
            m[r * 4 + k] = s;
        }
    return m;
}

}  // namespace

Vec3 lidar_to_rect(const Vec3& p, const Calib& calib) {
    const std::array<double, 12> m = velo_to_rect(calib);
    Vec3 out;
    for (int r = 0; r < 3; ++r)
        out[r] = m[r * 4 + 0] * p[0] + m[r * 4 + 1] * p[1] + m[r * 4 + 2] * p[2] + m[r * 4 + 3];
    return out;
}

Vec3 rect_to_lidar(const Vec3& p, const Calib& calib) {
    const std::array<double, 12> m = velo_to_rect(calib);
    // Solve A x = p - t with A the 3x3 part, by the adjugate (A is a rotation up to rounding).
    const double a = m[0], b = m[1], c = m[2], d = m[4], e = m[5], f = m[6], g = m[8], h = m[9],
                 i = m[10];
    const double det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g);
    LSF_CHECK(std::fabs(det) > 1e-12, "rect_to_lidar: singular R0_rect * Tr_velo_to_cam (det %g)", det);
    const double q0 = p[0] - m[3], q1 = p[1] - m[7], q2 = p[2] - m[11];
    const double inv[9] = {(e * i - f * h), -(b * i - c * h), (b * f - c * e),
                           -(d * i - f * g), (a * i - c * g), -(a * f - c * d),
                           (d * h - e * g), -(a * h - b * g), (a * e - b * d)};
    return {(inv[0] * q0 + inv[1] * q1 + inv[2] * q2) / det,
            (inv[3] * q0 + inv[4] * q1 + inv[5] * q2) / det,
            (inv[6] * q0 + inv[7] * q1 + inv[8] * q2) / det};
}

Vec3 rect_to_image(const Vec3& p, const Calib& calib) {
    const auto& P = calib.P2;
    const double u = P[0] * p[0] + P[1] * p[1] + P[2] * p[2] + P[3];
    const double v = P[4] * p[0] + P[5] * p[1] + P[6] * p[2] + P[7];
    const double w = P[8] * p[0] + P[9] * p[1] + P[10] * p[2] + P[11];
    return {u / w, v / w, w - P[11]};
}

Box3D camera_to_lidar(const CameraBox& cam, const Calib& calib) {
    const Vec3 c = rect_to_lidar({cam.x, cam.y, cam.z}, calib);
    Box3D b;
    b.x = c[0];
    b.y = c[1];
    b.z = c[2] + cam.h / 2;
    b.l = cam.l;
    b.w = cam.w;
    b.h = cam.h;
    b.yaw = -(cam.ry + kPi / 2);
    return b;
}

CameraBox lidar_to_camera(const Box3D& box, const Calib& calib) {
    const Vec3 c = lidar_to_rect({box.x, box.y, box.z - box.h / 2}, calib);
    CameraBox cam;
    cam.h = box.h;
    cam.w = box.w;
    cam.l = box.l;
    cam.x = c[0];
    cam.y = c[1];
    cam.z = c[2];
    cam.ry = -box.yaw - kPi / 2;
    return cam;
}

double observation_alpha(const Box3D& box) {
    return -std::atan2(-box.y, box.x) + (-box.yaw - kPi / 2);
}

double limit_period(double angle, double offset, double period) {
    return angle - std::floor(angle / period + offset) * period;
}

Corners box_corners(const Box3D& b) {
    static const double sx[8] = {1, 1, -1, -1, 1, 1, -1, -1};
    static const double sy[8] = {1, -1, -1, 1, 1, -1, -1, 1};
    static const double sz[8] = {-1, -1, -1, -1, 1, 1, 1, 1};
    const double c = std::cos(b.yaw), s = std::sin(b.yaw);
    Corners out;
    for (int k = 0; k < 8; ++k) {
        const double lx = sx[k] * b.l / 2, ly = sy[k] * b.w / 2, lz = sz[k] * b.h / 2;
        out[k] = {b.x + c * lx - s * ly, b.y + s * lx + c * ly, b.z + lz};
    }
    return out;
}

Corners camera_box_corners(const CameraBox& b) {
    static const double sx[8] = {1, 1, -1, -1, 1, 1, -1, -1};
    static const double sz[8] = {1, -1, -1, 1, 1, -1, -1, 1};
    const double c = std::cos(b.ry), s = std::sin(b.ry);
    Corners out;
    for (int k = 0; k < 8; ++k) {
        const double lx = sx[k] * b.l / 2, lz = sz[k] * b.w / 2, ly = k < 4 ? 0.0 : -b.h;
        // Row vector times R_y as in OpenPCDet: x' = x c + z s, z' = -x s + z c.
        out[k] = {b.x + lx * c + lz * s, b.y + ly, b.z - lx * s + lz * c};
    }
    return out;
}

bool point_in_box(const Box3D& b, double x, double y, double z) {
    if (std::fabs(z - b.z) > b.h / 2) return false;
    const double c = std::cos(-b.yaw), s = std::sin(-b.yaw);
    const double dx = x - b.x, dy = y - b.y;
    const double lx = dx * c - dy * s, ly = dx * s + dy * c;
    return lx > -b.l / 2 && lx < b.l / 2 && ly > -b.w / 2 && ly < b.w / 2;
}

std::vector<int32_t> points_in_boxes(const float* xyz, size_t n, size_t stride,
                                     const std::vector<Box3D>& boxes) {
    LSF_CHECK(stride >= 3, "points_in_boxes: stride %zu < 3", stride);
    LSF_CHECK(n == 0 || xyz != nullptr, "points_in_boxes: null points");
    std::vector<int32_t> out(n, -1);
    // Per box: the circumscribed radius in BEV for a cheap reject.
    std::vector<double> r2(boxes.size());
    for (size_t j = 0; j < boxes.size(); ++j)
        r2[j] = (boxes[j].l * boxes[j].l + boxes[j].w * boxes[j].w) / 4;
    const long long nn = static_cast<long long>(n);
#pragma omp parallel for schedule(static)
    for (long long i = 0; i < nn; ++i) {
        const float* p = xyz + static_cast<size_t>(i) * stride;
        for (size_t j = 0; j < boxes.size(); ++j) {
            const double dx = p[0] - boxes[j].x, dy = p[1] - boxes[j].y;
            if (dx * dx + dy * dy > r2[j]) continue;
            if (point_in_box(boxes[j], p[0], p[1], p[2])) {
                out[static_cast<size_t>(i)] = static_cast<int32_t>(j);
                break;
            }
        }
    }
    return out;
}

std::vector<int> count_points_in_boxes(const float* xyz, size_t n, size_t stride, const std::vector<Box3D>& boxes) {
    LSF_CHECK(stride >= 3, "count_points_in_boxes: stride %zu < 3", stride);
    LSF_CHECK(n == 0 || xyz != nullptr, "count_points_in_boxes: null points");
    std::vector<int> counts(boxes.size(), 0);
    for (size_t b = 0; b < boxes.size(); ++b) {
        const Box3D& bx = boxes[b];
        double r2 = 0.25 * (bx.l * bx.l + bx.w * bx.w);  // circumscribed radius in BEV: a cheap reject
        for (size_t i = 0; i < n; ++i) {
            const float* p = xyz + i * stride;
            double dx = p[0] - bx.x, dy = p[1] - bx.y;
            if (dx * dx + dy * dy > r2) continue;
            counts[b] += point_in_box(bx, p[0], p[1], p[2]);
        }
    }
    return counts;
}

std::array<double, 4> project_to_image_box(const CameraBox& box, const Calib& calib, int image_w,
                                           int image_h) {
    const Corners cs = camera_box_corners(box);
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    for (const Vec3& p : cs) {
        const Vec3 uv = rect_to_image(p, calib);
        x0 = std::min(x0, uv[0]);
        y0 = std::min(y0, uv[1]);
        x1 = std::max(x1, uv[0]);
        y1 = std::max(y1, uv[1]);
    }
    if (image_w > 0 && image_h > 0) {
        x0 = std::clamp(x0, 0.0, image_w - 1.0);
        x1 = std::clamp(x1, 0.0, image_w - 1.0);
        y0 = std::clamp(y0, 0.0, image_h - 1.0);
        y1 = std::clamp(y1, 0.0, image_h - 1.0);
    }
    return {x0, y0, x1, y1};
}

}  // namespace lsf
