// deconv_patch_fwd_gemm / deconv_patch_bwd_gemm: see deconv_gemm.h.
#include "lib/kernels/deconv_gemm.h"

#include <algorithm>
#include <memory>

#include "lib/core/allocator.h"
#include "lib/kernels/gemm.h"

namespace lsf::kernels {
namespace {

// One batch item between its patch layout y (Co, H k, W k) and columns z (P, HW):
// y[o, h k + i, q k + j] = z[(o k + i) k + j, h W + q]. to_patches: src = z, dst = y; else the reverse.
template <class T> void move_patches(const DeconvPatchShape& s, const T* src, T* dst, bool to_patches) {
    const int64_t k = s.k, H = s.H, W = s.W, HW = H * W;
#pragma omp parallel for collapse(2) schedule(static) if (s.P() * HW > 65536)
    for (int64_t o = 0; o < s.Co; ++o)
        for (int64_t h = 0; h < H; ++h)
            for (int64_t i = 0; i < k; ++i)
                for (int64_t j = 0; j < k; ++j) {
                    const int64_t y0 = ((o * H + h) * k + i) * W * k + j, z0 = ((o * k + i) * k + j) * HW + h * W;
                    if (to_patches)
                        for (int64_t q = 0; q < W; ++q) dst[y0 + q * k] = src[z0 + q];
                    else
                        for (int64_t q = 0; q < W; ++q) dst[z0 + q] = src[y0 + q * k];
                }
}

// Scratch (P, HW) for one batch item's columns; none when k = 1 (the columns are y itself).
template <class T> std::shared_ptr<uint8_t> columns_buffer(const DeconvPatchShape& s) {
    return s.k == 1 ? nullptr : allocate_storage(sizeof(T) * size_t(s.P() * s.H * s.W));
}

}  // namespace

template <class T> void deconv_patch_fwd_gemm(const DeconvPatchShape& s, const T* x, const T* w, T* y) {
    const int64_t P = s.P(), HW = s.H * s.W;
    std::shared_ptr<uint8_t> buf = columns_buffer<T>(s);
    for (int64_t n = 0; n < s.B; ++n) {
        T* yn = y + n * P * HW;
        T* z = buf ? reinterpret_cast<T*>(buf.get()) : yn;
        gemm<T>(true, false, P, HW, s.Ci, T(1), w, P, x + n * s.Ci * HW, HW, T(0), z, HW);  // Z = w^T x
        if (buf) move_patches(s, z, yn, true);
    }
}

template <class T>
void deconv_patch_bwd_gemm(const DeconvPatchShape& s, const T* x, const T* w, const T* dy, T* dx, T* dw) {
    if (!dx && !dw) return;
    const int64_t P = s.P(), HW = s.H * s.W;
    if (dw && s.B == 0) std::fill(dw, dw + s.Ci * P, T(0));
    std::shared_ptr<uint8_t> buf = columns_buffer<T>(s);
    for (int64_t n = 0; n < s.B; ++n) {
        const T* dyn = dy + n * P * HW;
        T* z = reinterpret_cast<T*>(buf.get());
        if (buf) move_patches(s, dyn, z, false);  // dZ = dy's patches as columns
        const T* dz = buf ? z : dyn;
        if (dx) gemm<T>(false, false, s.Ci, HW, P, T(1), w, P, dz, HW, T(0), dx + n * s.Ci * HW, HW);
        if (dw) gemm<T>(false, true, s.Ci, P, HW, T(1), x + n * s.Ci * HW, HW, dz, HW, T(n ? 1 : 0), dw, P);
    }
}

template void deconv_patch_fwd_gemm<float>(const DeconvPatchShape&, const float*, const float*, float*);
template void deconv_patch_fwd_gemm<double>(const DeconvPatchShape&, const double*, const double*, double*);
template void deconv_patch_bwd_gemm<float>(const DeconvPatchShape&, const float*, const float*, const float*, float*,
                                           float*);
template void deconv_patch_bwd_gemm<double>(const DeconvPatchShape&, const double*, const double*, const double*,
                                            double*, double*);

}  // namespace lsf::kernels
