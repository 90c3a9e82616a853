// bev_roi_grid_pool: see roi_grid_pool.h. grid_sample's bilinear rule: the four neighbours of
// (px, py), weights (1 - fx, fx) x (1 - fy, fy), neighbours outside [0, W-1] x [0, H-1] count 0.
#include "detectors/roi_heads/roi_grid_pool.h"

#include <cmath>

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
    LSF_CHECK(features.dim() == 4 && features.size(0) == rois.batch && features.dtype() == DType::f32,
              "roi_grid_pool: expected f32 features (B=%lld, C, H, W), got %s", (long long)rois.batch,
              features.str().c_str());
    LSF_CHECK(G >= 1, "roi_grid_pool: GRID_SIZE %d", G);
    const Tensor f = features.detach();
    const int64_t B = f.size(0), C = f.size(1), H = f.size(2), W = f.size(3), R = rois.num_rois;
    Tensor out = Tensor::zeros({B * R, C, G, G});
    const float* src = f.data<float>();
    float* dst = out.data<float>();
    std::vector<int64_t> idx(size_t(G * G * 4));
    std::vector<float> wgt(size_t(G * G * 4));
    for (int64_t b = 0; b < B; ++b)
        for (int64_t r = 0; r < R; ++r) {
            for (int i = 0; i < G; ++i)  // the 4 taps of every grid point: index (-1 = outside), weight
                for (int j = 0; j < G; ++j) {
                    double px, py;
                    roi_grid_point(rois.box(b, r), grid, G, i, j, &px, &py);
                    const double x0 = std::floor(px), y0 = std::floor(py), fx = px - x0, fy = py - y0;
                    for (int t = 0; t < 4; ++t) {
                        const int64_t xx = int64_t(x0) + (t & 1), yy = int64_t(y0) + (t >> 1);
                        const size_t k = size_t((i * G + j) * 4 + t);
                        const bool in = xx >= 0 && xx < W && yy >= 0 && yy < H;
                        idx[k] = in ? yy * W + xx : -1;
                        wgt[k] = float((t & 1 ? fx : 1 - fx) * (t >> 1 ? fy : 1 - fy));
                    }
                }
            const float* plane = src + b * C * H * W;
            float* o = dst + (b * R + r) * C * G * G;
            for (int64_t c = 0; c < C; ++c, plane += H * W, o += G * G)
                for (int p = 0; p < G * G; ++p) {
                    float acc = 0.f;
                    for (int t = 0; t < 4; ++t) {
                        const int64_t k = idx[size_t(p * 4 + t)];
                        if (k >= 0) acc += wgt[size_t(p * 4 + t)] * plane[k];
                    }
                    o[p] = acc;
                }
        }
    return out;
}

}  // namespace lsf::det
