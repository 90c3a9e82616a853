// Direct-loop reference convolution kernels (see conv2d_ref.h). The innermost loop runs over a
// contiguous output row, restricted to the columns whose input tap lies inside the image.
#include "lib/kernels/conv2d_ref.h"

#include <algorithm>

namespace lsf::kernels {
namespace {

// Output columns [lo, hi) whose input column ow * s - p + j lies in [0, W).
inline void col_range(const Conv2dShape& s, int64_t j, int64_t& lo, int64_t& hi) {
    const int64_t off = s.pad - j;  // iw = ow * stride - off
    lo = off > 0 ? (off + s.stride - 1) / s.stride : 0;
    hi = std::min(s.Wo, (s.W - 1 + off) / s.stride + 1);
    if (s.W - 1 + off < 0) hi = 0;
}

}  // namespace

Conv2dShape conv2d_shape(int64_t B, int64_t Ci, int64_t H, int64_t W, int64_t Co, int64_t kh, int64_t kw,
                         int64_t stride, int64_t pad) {
    Conv2dShape s;
    s.B = B, s.Ci = Ci, s.H = H, s.W = W, s.Co = Co, s.kh = kh, s.kw = kw, s.stride = stride, s.pad = pad;
    s.Ho = (H + 2 * pad - kh) / stride + 1;
    s.Wo = (W + 2 * pad - kw) / stride + 1;
    return s;
}

template <class T> void conv2d_fwd_ref(const Conv2dShape& s, const T* x, const T* w, const T* b, T* y) {
    const int64_t HW = s.H * s.W, OHW = s.Ho * s.Wo;
#pragma omp parallel for schedule(static) if (s.flops() > 1e5)
    for (int64_t bc = 0; bc < s.B * s.Co; ++bc) {
        const int64_t n = bc / s.Co, co = bc % s.Co;
        T* yp = y + bc * OHW;
        for (int64_t k = 0; k < OHW; ++k) yp[k] = b ? b[co] : T(0);
        for (int64_t ci = 0; ci < s.Ci; ++ci) {
            const T* xp = x + (n * s.Ci + ci) * HW;
            for (int64_t i = 0; i < s.kh; ++i)
                for (int64_t j = 0; j < s.kw; ++j) {
                    const T wv = w[((co * s.Ci + ci) * s.kh + i) * s.kw + j];
                    int64_t lo, hi;
                    col_range(s, j, lo, hi);
                    for (int64_t oh = 0; oh < s.Ho; ++oh) {
                        const int64_t ih = oh * s.stride - s.pad + i;
                        if (ih < 0 || ih >= s.H) continue;
                        const T* xr = xp + ih * s.W - s.pad + j;
                        T* yr = yp + oh * s.Wo;
                        for (int64_t ow = lo; ow < hi; ++ow) yr[ow] += wv * xr[ow * s.stride];
                    }
                }
        }
    }
}

template <class T> void conv2d_bwd_data_ref(const Conv2dShape& s, const T* dy, const T* w, T* dx) {
    const int64_t HW = s.H * s.W, OHW = s.Ho * s.Wo;
#pragma omp parallel for schedule(static) if (s.flops() > 1e5)
    for (int64_t bc = 0; bc < s.B * s.Ci; ++bc) {
        const int64_t n = bc / s.Ci, ci = bc % s.Ci;
        T* dxp = dx + bc * HW;
        for (int64_t k = 0; k < HW; ++k) dxp[k] = T(0);
        for (int64_t co = 0; co < s.Co; ++co) {
            const T* gp = dy + (n * s.Co + co) * OHW;
            for (int64_t i = 0; i < s.kh; ++i)
                for (int64_t j = 0; j < s.kw; ++j) {
                    const T wv = w[((co * s.Ci + ci) * s.kh + i) * s.kw + j];
                    int64_t lo, hi;
                    col_range(s, j, lo, hi);
                    for (int64_t oh = 0; oh < s.Ho; ++oh) {
                        const int64_t ih = oh * s.stride - s.pad + i;
                        if (ih < 0 || ih >= s.H) continue;
                        T* xr = dxp + ih * s.W - s.pad + j;
                        const T* gr = gp + oh * s.Wo;
                        for (int64_t ow = lo; ow < hi; ++ow) xr[ow * s.stride] += wv * gr[ow];
                    }
                }
        }
    }
}

template <class T> void conv2d_bwd_weights_ref(const Conv2dShape& s, const T* x, const T* dy, T* dw, T* db) {
    const int64_t HW = s.H * s.W, OHW = s.Ho * s.Wo;
#pragma omp parallel for schedule(static) if (s.flops() > 1e5)
    for (int64_t oc = 0; oc < s.Co * s.Ci; ++oc) {
        const int64_t co = oc / s.Ci, ci = oc % s.Ci;
        for (int64_t i = 0; i < s.kh; ++i)
            for (int64_t j = 0; j < s.kw; ++j) {
                int64_t lo, hi;
                col_range(s, j, lo, hi);
                double acc = 0;
                for (int64_t n = 0; n < s.B; ++n) {
                    const T* xp = x + (n * s.Ci + ci) * HW;
                    const T* gp = dy + (n * s.Co + co) * OHW;
                    for (int64_t oh = 0; oh < s.Ho; ++oh) {
                        const int64_t ih = oh * s.stride - s.pad + i;
                        if (ih < 0 || ih >= s.H) continue;
                        const T* xr = xp + ih * s.W - s.pad + j;
                        const T* gr = gp + oh * s.Wo;
                        T row = 0;
                        for (int64_t ow = lo; ow < hi; ++ow) row += gr[ow] * xr[ow * s.stride];
                        acc += double(row);
                    }
                }
                dw[(oc * s.kh + i) * s.kw + j] = T(acc);
            }
    }
    if (db) channel_sum(dy, db, s.B, s.Co, OHW);
}

template <class T> void add_channel_bias(T* y, const T* b, int64_t B, int64_t C, int64_t HW) {
#pragma omp parallel for schedule(static) if (B * C * HW > 65536)
    for (int64_t bc = 0; bc < B * C; ++bc) {
        T* p = y + bc * HW;
        const T v = b[bc % C];
        for (int64_t k = 0; k < HW; ++k) p[k] += v;
    }
}

template <class T> void channel_sum(const T* g, T* db, int64_t B, int64_t C, int64_t HW) {
#pragma omp parallel for schedule(static) if (B * C * HW > 65536)
    for (int64_t c = 0; c < C; ++c) {
        double acc = 0;
        for (int64_t n = 0; n < B; ++n) {
            const T* p = g + (n * C + c) * HW;
            for (int64_t k = 0; k < HW; ++k) acc += double(p[k]);
        }
        db[c] = T(acc);
    }
}

#define LSF_INSTANTIATE_CONV(T)                                                                 \
    template void conv2d_fwd_ref<T>(const Conv2dShape&, const T*, const T*, const T*, T*);        \
    template void conv2d_bwd_data_ref<T>(const Conv2dShape&, const T*, const T*, T*);             \
    template void conv2d_bwd_weights_ref<T>(const Conv2dShape&, const T*, const T*, T*, T*);      \
    template void add_channel_bias<T>(T*, const T*, int64_t, int64_t, int64_t);                   \
    template void channel_sum<T>(const T*, T*, int64_t, int64_t, int64_t);
LSF_INSTANTIATE_CONV(float)
LSF_INSTANTIATE_CONV(double)
#undef LSF_INSTANTIATE_CONV

}  // namespace lsf::kernels
