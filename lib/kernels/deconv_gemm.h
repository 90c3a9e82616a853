// Transposed 2-D convolution with kernel == stride and no padding (OpenPCDet's BEV deblocks, k = s = 1
// and k = s = 2) as plain GEMMs on the NCHW buffers: each input pixel owns its own k x k output
// patch, so with w (Ci, Co, k, k) viewed as (Ci, P), P = Co k k, one batch item is
// Z (P, HW) = w^T x (Ci, HW), scattered into y's patches (k = 1: Z is y). No layout reorders.
// The general case stays on conv2d_ref / conv2d_onednn (lib/ops/ops_conv.cpp); tested against
// textbook loops in tests/core/test_conv.cpp. GEMMs are gemm.h's: bits independent of thread count.
#pragma once
#include <cstdint>

namespace lsf::kernels {

// x (B, Ci, H, W), w (Ci, Co, k, k), y (B, Co, H k, W k).
struct DeconvPatchShape {
    int64_t B = 0, Ci = 0, H = 0, W = 0, Co = 0, k = 1;
    int64_t P() const { return Co * k * k; }  // columns of w viewed as (Ci, P)
};

// y = conv_transpose(x, w), no bias (overwrites y).
template <class T> void deconv_patch_fwd_gemm(const DeconvPatchShape& s, const T* x, const T* w, T* y);

// dx (B, Ci, H, W) = w dZ and dw (Ci, P) = sum over the batch of x dZ^T, dZ = dy's patches as (P, HW);
// both overwrite, either may be null to skip it.
template <class T>
void deconv_patch_bwd_gemm(const DeconvPatchShape& s, const T* x, const T* w, const T* dy, T* dx, T* dw);

}  // namespace lsf::kernels
