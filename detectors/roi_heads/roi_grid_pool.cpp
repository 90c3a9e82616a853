// bev_roi_grid_pool: see roi_grid_pool.h. The grid points of every ROI in pixel coordinates, then
// lib/ops bilinear_sample (grid_sample's bilinear rule: the four neighbours of (px, py), weights
// (1 - fx, fx) x (1 - fy, fy), neighbours outside [0, W-1] x [0, H-1] count 0).
#include "detectors/roi_heads/roi_grid_pool.h"

#include <cmath>
#include <vector>

#include "lib/ops/ops.h"

namespace lsf::det {

void roi_grid_point(const float* b, const sparse::GridInfo& g, int G, int i, int j, double* px, double* py) {
    const double sx = g.bev_pixel_x(), sy = g.bev_pixel_y();
    const double x0 = g.point_cloud_range[0], y0 = g.point_cloud_range[1];
    const double x1 = (b[0] - b[3] / 2.0 - x0) / sx, x2 = (b[0] + b[3] / 2.0 - x0) / sx;
    const double y1 = (b[1] - b[4] / 2.0 - y0) / sy, y2 = (b[1] + b[4] / 2.0 - y0) / sy;
    const double u = G == 1 ? 0.0 : -1.0 + 2.0 * j / (G - 1), v = G == 1 ? 0.0 : -1.0 + 2.0 * i / (G - 1);
    const double c = std::cos(double(b[6])), s = std::sin(double(b[6]));
    *px = (x1 + x2) / 2 + (x2 - x1) / 2 * (u * c - v * s);
    *py = (y1 + y2) / 2 + (y2 - y1) / 2 * (u * s + v * c);
}

Tensor bev_roi_grid_pool(const Tensor& features, const Rois& rois, const sparse::GridInfo& grid, int G) {
    LSF_CHECK(features.dim() == 4 && features.size(0) == rois.batch,
              "roi_grid_pool: expected features (B=%lld, C, H, W), got %s", (long long)rois.batch,
              features.str().c_str());
    LSF_CHECK(G >= 1, "roi_grid_pool: GRID_SIZE %d", G);
    const int64_t B = rois.batch, R = rois.num_rois, C = features.size(1);
    LSF_CHECK(int64_t(rois.boxes.size()) == B * R * 7, "roi_grid_pool: %zu box values for %lld x %lld ROIs (7 each)",
              rois.boxes.size(), (long long)B, (long long)R);
    std::vector<int64_t> frame(size_t(B * R));
    std::vector<double> px(size_t(B * R * G * G)), py(px.size());
    for (int64_t n = 0; n < B * R; ++n) {
        frame[size_t(n)] = n / R;
        for (int i = 0; i < G; ++i)
            for (int j = 0; j < G; ++j) {
                const size_t k = size_t((n * G + i) * G + j);
                roi_grid_point(rois.box(n / R, n % R), grid, G, i, j, &px[k], &py[k]);
            }
    }
    return reshape(bilinear_sample(features, frame, px, py), {B * R, C, G, G});
}

}  // namespace lsf::det
