// Plain reference kernels for 2-D convolution (NCHW activations, OIHW weights, groups = 1):
// forward, backward data and backward weights (+ bias) as direct loops. They are the oracle for the
// oneDNN path (conv2d_onednn.h), the f64 path of the gradient checks, and the fallback when oneDNN is
// off. A transposed convolution is the same three kernels with roles swapped (lib/ops/ops_conv.cpp).
// Each output plane / weight is written by one thread in a fixed order: thread-count independent.
#pragma once
#include <cstdint>

namespace lsf::kernels {

// Sizes of one convolution: x (B, Ci, H, W), w (Co, Ci, kh, kw), y (B, Co, Ho, Wo).
struct Conv2dShape {
    int64_t B = 0, Ci = 0, H = 0, W = 0, Co = 0, kh = 0, kw = 0, stride = 1, pad = 0, Ho = 0, Wo = 0;
    double flops() const { return 2.0 * double(B * Co * Ho * Wo) * double(Ci * kh * kw); }  // forward
};
// Fills Ho = (H + 2 pad - kh) / stride + 1 (and Wo); the caller checks Ho, Wo >= 1.
Conv2dShape conv2d_shape(int64_t B, int64_t Ci, int64_t H, int64_t W, int64_t Co, int64_t kh, int64_t kw,
                         int64_t stride, int64_t pad);

// y = conv(x, w) + b; b may be null.
template <class T> void conv2d_fwd_ref(const Conv2dShape& s, const T* x, const T* w, const T* b, T* y);
// dx = d conv / d x applied to dy (overwrites dx).
template <class T> void conv2d_bwd_data_ref(const Conv2dShape& s, const T* dy, const T* w, T* dx);
// dw = sum over the batch of dy (x) x-correlations (overwrites dw); db = sum of dy per channel if non-null.
template <class T> void conv2d_bwd_weights_ref(const Conv2dShape& s, const T* x, const T* dy, T* dw, T* db);

// y (B, C, HW) += b[c]; db[c] = sum of g (B, C, HW) over B and HW (double accumulation).
template <class T> void add_channel_bias(T* y, const T* b, int64_t B, int64_t C, int64_t HW);
template <class T> void channel_sum(const T* g, T* db, int64_t B, int64_t C, int64_t HW);

}  // namespace lsf::kernels
