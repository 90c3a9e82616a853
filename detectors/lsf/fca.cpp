// FCA losses (fca.h): roi_pooled after the LSF paper's L_FCA, roi_mask after 3DOD-LSF
// tools/train_utils/train_general_utils.py graph_loss with SECONDHead.get_rois_masks.
#include "detectors/lsf/fca.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lib/core/check.h"
#include "lib/ops/ops.h"

namespace lsf::det {
namespace {

template <class T> Tensor ge_mask(const Tensor& s, double tiny) {
    Tensor m = Tensor::empty(s.shape(), s.dtype());
    const T* p = s.data<T>();
    T* q = m.data<T>();
    for (int64_t i = 0; i < s.numel(); ++i) q[i] = p[i] >= T(tiny) ? T(1) : T(0);
    return m;
}

void check_full_rois(const Rois& rois, const char* what) {
    LSF_CHECK(rois.batch >= 1 && rois.num_rois >= 1, "%s: no shared ROIs (B %lld, R %lld)", what,
              (long long)rois.batch, (long long)rois.num_rois);
    LSF_CHECK(int64_t(rois.boxes.size()) == rois.batch * rois.num_rois * 7, "%s: %zu box values for (%lld, %lld, 7)",
              what, rois.boxes.size(), (long long)rois.batch, (long long)rois.num_rois);
    for (size_t b = 0; b < rois.count.size(); ++b)
        LSF_CHECK(rois.count[b] == rois.num_rois,
                  "%s: frame %zu has %lld of %lld shared ROIs (shared ROIs are sampled full, no padding)", what, b,
                  (long long)rois.count[b], (long long)rois.num_rois);
}

}  // namespace

Tensor safe_sqrt(const Tensor& s) {
    const bool f32 = s.dtype() == DType::f32;
    LSF_CHECK(f32 || s.dtype() == DType::f64, "safe_sqrt: needs f32 or f64, got %s", dtype_name(s.dtype()));
    const double tiny = f32 ? 1e-30 : 1e-300;
    Tensor mask;
    {
        NoGradGuard ng;
        Tensor v = s.detach();
        mask = f32 ? ge_mask<float>(v, tiny) : ge_mask<double>(v, tiny);
    }
    return mul(sqrt(clamp(s, tiny, std::numeric_limits<double>::infinity())), mask);
}

Tensor fca_roi_pooled(const Tensor& pooled_t, const Tensor& pooled_s, int64_t batch) {
    check_same_shape(pooled_t, pooled_s, "fca_roi_pooled");
    LSF_CHECK(pooled_t.dtype() == pooled_s.dtype(), "fca_roi_pooled: dtypes %s and %s differ",
              dtype_name(pooled_t.dtype()), dtype_name(pooled_s.dtype()));
    LSF_CHECK(pooled_s.dim() >= 2, "fca_roi_pooled: pooled features %s need (B * R, ...)", pooled_s.str().c_str());
    const int64_t n = pooled_s.size(0);
    LSF_CHECK(batch >= 1 && n >= batch && n % batch == 0, "fca_roi_pooled: %lld ROI rows for batch %lld",
              (long long)n, (long long)batch);
    Tensor d = sub(pooled_s, pooled_t.detach());
    Tensor sq = sum(reshape(mul(d, d), {n, -1}), {1});  // (B * R)
    return mul_scalar(sum(safe_sqrt(sq)), 1.0 / double(n));  // n = B * R
}

std::vector<double> fca_roi_footprints(const Rois& rois, const sparse::GridInfo& grid, int64_t height,
                                       int64_t width) {
    check_full_rois(rois, "fca_roi_mask");
    LSF_CHECK(height >= 1 && width >= 1, "fca_roi_mask: empty BEV map %lld x %lld", (long long)height,
              (long long)width);
    std::vector<double> m(size_t(rois.batch * height * width), 0.0);
    const float sx = float(grid.bev_pixel_x()), sy = float(grid.bev_pixel_y());
    const float mx = float(grid.point_cloud_range[0]), my = float(grid.point_cloud_range[1]);
    for (int64_t b = 0; b < rois.batch; ++b) {
        double* mb = m.data() + b * height * width;
        for (int64_t r = 0; r < rois.num_rois; ++r) {
            const float* box = rois.box(b, r);
            const float x1 = (box[0] - box[3] / 2 - mx) / sx, x2 = (box[0] + box[3] / 2 - mx) / sx;
            const float y1 = (box[1] - box[4] / 2 - my) / sy, y2 = (box[1] + box[4] / 2 - my) / sy;
            LSF_CHECK(std::isfinite(x1) && std::isfinite(x2) && std::isfinite(y1) && std::isfinite(y2),
                      "fca_roi_mask: shared ROI %lld of frame %lld is not finite", (long long)r, (long long)b);
            // integer index i inside iff x1 <= i <= x2, clipped to the map
            auto lo = [](float v, int64_t n) { return int64_t(std::clamp(std::ceil(double(v)), 0.0, double(n))); };
            auto hi = [](float v, int64_t n) { return int64_t(std::clamp(std::floor(double(v)), -1.0, double(n - 1))); };
            const int64_t i0 = lo(x1, width), i1 = hi(x2, width), j0 = lo(y1, height), j1 = hi(y2, height);
            if (i1 < i0 || j1 < j0) continue;
            const double w = 1.0 / double((i1 - i0 + 1) * (j1 - j0 + 1));
            for (int64_t j = j0; j <= j1; ++j)
                for (int64_t i = i0; i <= i1; ++i) mb[j * width + i] += w;
        }
    }
    return m;
}

Tensor fca_roi_mask(const Tensor& bev_t, const Tensor& bev_s, const Rois& rois, const sparse::GridInfo& grid) {
    check_same_shape(bev_t, bev_s, "fca_roi_mask");
    LSF_CHECK(bev_t.dtype() == bev_s.dtype(), "fca_roi_mask: dtypes %s and %s differ", dtype_name(bev_t.dtype()),
              dtype_name(bev_s.dtype()));
    LSF_CHECK(bev_s.dim() == 4, "fca_roi_mask: BEV maps %s need (B, C, H, W)", bev_s.str().c_str());
    const int64_t B = bev_s.size(0), H = bev_s.size(2), W = bev_s.size(3);
    LSF_CHECK(rois.batch == B, "fca_roi_mask: %lld frames of ROIs for %lld BEV maps", (long long)rois.batch,
              (long long)B);
    const std::vector<double> m = fca_roi_footprints(rois, grid, H, W);
    Tensor mask = Tensor::from_vector<double>(m, {B, H, W});
    if (bev_s.dtype() != DType::f64) mask = mask.to(bev_s.dtype());
    Tensor d = sub(bev_s, bev_t.detach());
    Tensor dist = safe_sqrt(sum(mul(d, d), {1}));  // (B, H, W) channel L2 per pixel
    return mul_scalar(sum(mul(dist, mask)), 1.0 / double(B * rois.num_rois));
}

}  // namespace lsf::det
