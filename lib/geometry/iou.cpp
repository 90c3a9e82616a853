// Rotated rectangle intersection (convex clipping), BEV / 3D / nearest-BEV IoU (see iou.h).
// OpenPCDet pcdet/ops/iou3d_nms/src/iou3d_nms_kernel.cu (box_overlap) does the same in float.
#include "lib/geometry/iou.h"

#include <algorithm>
#include <cmath>

#include "lib/geometry/transforms.h"

namespace lsf {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Counter-clockwise corners (x0, y0, ..., x3, y3).
void rect_corners(const RotRect& r, double* xy) {
    const double c = std::cos(r.angle), s = std::sin(r.angle);
    const double hl = std::fabs(r.len) / 2, hw = std::fabs(r.wid) / 2;
    static const double su[4] = {1, -1, -1, 1}, sv[4] = {1, 1, -1, -1};
    for (int k = 0; k < 4; ++k) {
        const double du = su[k] * hl, dv = sv[k] * hw;
        xy[2 * k] = r.cx + c * du - s * dv;
        xy[2 * k + 1] = r.cy + s * du + c * dv;
    }
}

// Is the angle a multiple of pi/2 (so the rectangle is axis-aligned)? Sets *swap when the
// rectangle's length lies along y.
bool axis_aligned(double angle, bool* swap) {
    const double q = angle / (kPi / 2);
    const double k = std::nearbyint(q);
    if (std::fabs(q - k) > 1e-12) return false;
    *swap = (static_cast<long long>(k) % 2) != 0;
    return true;
}

double aligned_overlap(const RotRect& a, bool swap_a, const RotRect& b, bool swap_b) {
    const double ax = (swap_a ? std::fabs(a.wid) : std::fabs(a.len)) / 2;
    const double ay = (swap_a ? std::fabs(a.len) : std::fabs(a.wid)) / 2;
    const double bx = (swap_b ? std::fabs(b.wid) : std::fabs(b.len)) / 2;
    const double by = (swap_b ? std::fabs(b.len) : std::fabs(b.wid)) / 2;
    const double ix = std::min(a.cx + ax, b.cx + bx) - std::max(a.cx - ax, b.cx - bx);
    const double iy = std::min(a.cy + ay, b.cy + by) - std::max(a.cy - ay, b.cy - by);
    return ix > 0 && iy > 0 ? ix * iy : 0.0;
}

}  // namespace

double polygon_area(const double* xy, int n) {
    double s = 0;
    for (int i = 0; i < n; ++i) {
        const int j = (i + 1) % n;
        s += xy[2 * i] * xy[2 * j + 1] - xy[2 * j] * xy[2 * i + 1];
    }
    return s / 2;
}

double rect_intersection_area(const RotRect& a, const RotRect& b) {
    if (a.len == 0 || a.wid == 0 || b.len == 0 || b.wid == 0) return 0.0;
    // Circumscribed circles disjoint -> no overlap.
    const double ra = std::hypot(a.len, a.wid) / 2, rb = std::hypot(b.len, b.wid) / 2;
    const double dx = a.cx - b.cx, dy = a.cy - b.cy;
    if (dx * dx + dy * dy >= (ra + rb) * (ra + rb)) return 0.0;
    bool sa = false, sb = false;
    if (axis_aligned(a.angle, &sa) && axis_aligned(b.angle, &sb))
        return aligned_overlap(a, sa, b, sb);

    // Clip polygon P (starts as a's corners) by each edge of b (CCW: inside is left, cross >= 0).
    double cb[8];
    rect_corners(b, cb);
    double P[2 * 16], Q[2 * 16];
    int np = 4;
    rect_corners(a, P);
    for (int e = 0; e < 4 && np > 0; ++e) {
        const double ex0 = cb[2 * e], ey0 = cb[2 * e + 1];
        const double ex1 = cb[2 * ((e + 1) % 4)], ey1 = cb[2 * ((e + 1) % 4) + 1];
        const double ux = ex1 - ex0, uy = ey1 - ey0;
        int nq = 0;
        for (int i = 0; i < np; ++i) {
            const int j = (i + 1) % np;
            const double pix = P[2 * i], piy = P[2 * i + 1], pjx = P[2 * j], pjy = P[2 * j + 1];
            const double di = ux * (piy - ey0) - uy * (pix - ex0);
            const double dj = ux * (pjy - ey0) - uy * (pjx - ex0);
            if (di >= 0) {
                Q[2 * nq] = pix;
                Q[2 * nq + 1] = piy;
                ++nq;
            }
            if ((di >= 0) != (dj >= 0)) {  // the edge crosses the clip line
                const double t = di / (di - dj);
                Q[2 * nq] = pix + t * (pjx - pix);
                Q[2 * nq + 1] = piy + t * (pjy - piy);
                ++nq;
            }
        }
        np = nq;
        std::copy(Q, Q + 2 * nq, P);
    }
    if (np < 3) return 0.0;
    return std::max(0.0, polygon_area(P, np));
}

double iou_bev(const Box3D& a, const Box3D& b) {
    const double inter = rect_intersection_area(bev_rect(a), bev_rect(b));
    const double uni = std::fabs(a.l * a.w) + std::fabs(b.l * b.w) - inter;
    return inter / std::max(uni, 1e-6);
}

double iou_3d(const Box3D& a, const Box3D& b) {
    const double oh = std::min(a.z + a.h / 2, b.z + b.h / 2) - std::max(a.z - a.h / 2, b.z - b.h / 2);
    if (oh <= 0) return 0.0;
    const double inter = rect_intersection_area(bev_rect(a), bev_rect(b)) * oh;
    const double uni = std::fabs(a.l * a.w * a.h) + std::fabs(b.l * b.w * b.h) - inter;
    return inter / std::max(uni, 1e-6);
}

double iou_bev_nearest(const Box3D& a, const Box3D& b) {
    auto aligned = [](const Box3D& x, double* x0, double* y0, double* x1, double* y1) {
        const double r = std::fabs(limit_period(x.yaw, 0.5, kPi));
        const double dx = r < kPi / 4 ? x.l : x.w, dy = r < kPi / 4 ? x.w : x.l;
        *x0 = x.x - dx / 2;
        *y0 = x.y - dy / 2;
        *x1 = x.x + dx / 2;
        *y1 = x.y + dy / 2;
    };
    double ax0, ay0, ax1, ay1, bx0, by0, bx1, by1;
    aligned(a, &ax0, &ay0, &ax1, &ay1);
    aligned(b, &bx0, &by0, &bx1, &by1);
    const double ix = std::max(0.0, std::min(ax1, bx1) - std::max(ax0, bx0));
    const double iy = std::max(0.0, std::min(ay1, by1) - std::max(ay0, by0));
    const double inter = ix * iy;
    const double uni = (ax1 - ax0) * (ay1 - ay0) + (bx1 - bx0) * (by1 - by0) - inter;
    return inter / std::max(uni, 1e-6);
}

std::vector<double> iou_matrix(const std::vector<Box3D>& a, const std::vector<Box3D>& b,
                               IouKind kind) {
    std::vector<double> out(a.size() * b.size(), 0.0);
    const long long na = static_cast<long long>(a.size());
#pragma omp parallel for schedule(dynamic, 16)
    for (long long i = 0; i < na; ++i) {
        double* row = out.data() + static_cast<size_t>(i) * b.size();
        for (size_t j = 0; j < b.size(); ++j) {
            switch (kind) {
                case IouKind::kBev: row[j] = iou_bev(a[i], b[j]); break;
                case IouKind::k3d: row[j] = iou_3d(a[i], b[j]); break;
                case IouKind::kBevNearest: row[j] = iou_bev_nearest(a[i], b[j]); break;
            }
        }
    }
    return out;
}

}  // namespace lsf
