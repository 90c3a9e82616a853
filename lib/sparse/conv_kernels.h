// Sparse-convolution compute kernels: raw pointers and a kernel map in, features out.
// Forward  y[out] += x[in] . W[k]        for every pair of every offset k (spconv's gather-GEMM-scatter)
// dX       dx[in] += dy[out] . W[k]^T     (the same kernel on the transposed map and weights)
// dW       dW[k]  += x[in]^T . dy[out]    (per offset, register-blocked over (C_in, C_out) tiles)
// The fast path fuses gather and scatter into an AVX-512 register-blocked GEMM: rows are read
// straight from x through the pair list and results are added straight into y, so gathered
// panels never round-trip through memory (docs/performance.md). Offsets run one after another;
// within an offset the pairs' output rows are distinct, so threads split rows without atomics and
// every output sees the same summation order for any thread count. Reference kernels are kept.
// Weight layout: w (K, C_in, C_out) row-major, k = (kz*KH + ky)*KW + kx (docs/sparse.md).
#pragma once
#include <cstdint>

#include "lib/sparse/kernel_map.h"

namespace lsf::sparse {

// A read-only view of a kernel map, optionally transposed (inverse conv, dX) without copying.
struct PairView {
    int kernel_volume = 0;
    int64_t n_in = 0, n_out = 0;
    int identity_offset = -1;
    const int64_t* start = nullptr;
    const int32_t* in = nullptr;
    const int32_t* out = nullptr;
    int64_t count(int k) const { return k == identity_offset ? n_in : start[k + 1] - start[k]; }
};
PairView pair_view(const KernelMap& m, bool transposed = false);

// Fast kernels (f32). x (n_in, cin), w (K, cin, cout), y (n_out, cout); outputs are overwritten.
void sconv_forward(const float* x, int cin, const float* w, int cout, const PairView& m, float* y);
void sconv_backward_input(const float* dy, int cout, const float* w, int cin, const PairView& m, float* dx);
void sconv_backward_weight(const float* x, int cin, const float* dy, int cout, const PairView& m, float* dw);

// Reference kernels (plain loops, any float type); same contracts.
template <class T>
void sconv_forward_ref(const T* x, int cin, const T* w, int cout, const PairView& m, T* y);
template <class T>
void sconv_backward_input_ref(const T* dy, int cout, const T* w, int cin, const PairView& m, T* dx);
template <class T>
void sconv_backward_weight_ref(const T* x, int cin, const T* dy, int cout, const PairView& m, T* dw);

// True when the AVX-512 path is compiled in (otherwise the fast entry points run the reference).
bool sconv_has_avx512();

}  // namespace lsf::sparse
