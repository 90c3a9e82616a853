// Sparse-convolution kernels (see conv_kernels.h): AVX-512 fused gather-GEMM-scatter micro-kernels,
// their OpenMP drivers, and the plain reference loops they are tested against.
#include "lib/sparse/conv_kernels.h"

#include <algorithm>
#include <cstring>
#include <vector>

#if defined(__AVX512F__)
#include <immintrin.h>
// GCC 12 reports a false -Wmaybe-uninitialized inside avx512fintrin.h for masked loads.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#include "lib/core/check.h"

namespace lsf::sparse {

PairView pair_view(const KernelMap& m, bool transposed) {
    PairView v;
    v.kernel_volume = m.kernel_volume;
    v.n_in = transposed ? m.n_out : m.n_in;
    v.n_out = transposed ? m.n_in : m.n_out;
    v.identity_offset = m.identity_offset;
    v.start = m.start.data();
    v.in = transposed ? m.out.data() : m.in.data();
    v.out = transposed ? m.in.data() : m.out.data();
    return v;
}

// ---------------- reference kernels ----------------

template <class T>
void sconv_forward_ref(const T* x, int cin, const T* w, int cout, const PairView& m, T* y) {
    std::fill(y, y + m.n_out * cout, T(0));
    for (int k = 0; k < m.kernel_volume; ++k) {
        const T* wk = w + int64_t(k) * cin * cout;
        for (int64_t p = 0; p < m.count(k); ++p) {
            int64_t i = k == m.identity_offset ? p : m.in[m.start[k] + p];
            int64_t o = k == m.identity_offset ? p : m.out[m.start[k] + p];
            for (int ci = 0; ci < cin; ++ci)
                for (int co = 0; co < cout; ++co) y[o * cout + co] += x[i * cin + ci] * wk[ci * cout + co];
        }
    }
}

template <class T>
void sconv_backward_input_ref(const T* dy, int cout, const T* w, int cin, const PairView& m, T* dx) {
    std::fill(dx, dx + m.n_in * cin, T(0));
    for (int k = 0; k < m.kernel_volume; ++k) {
        const T* wk = w + int64_t(k) * cin * cout;
        for (int64_t p = 0; p < m.count(k); ++p) {
            int64_t i = k == m.identity_offset ? p : m.in[m.start[k] + p];
            int64_t o = k == m.identity_offset ? p : m.out[m.start[k] + p];
            for (int ci = 0; ci < cin; ++ci)
                for (int co = 0; co < cout; ++co) dx[i * cin + ci] += dy[o * cout + co] * wk[ci * cout + co];
        }
    }
}

template <class T>
void sconv_backward_weight_ref(const T* x, int cin, const T* dy, int cout, const PairView& m, T* dw) {
    std::fill(dw, dw + int64_t(m.kernel_volume) * cin * cout, T(0));
    for (int k = 0; k < m.kernel_volume; ++k) {
        T* dwk = dw + int64_t(k) * cin * cout;
        for (int64_t p = 0; p < m.count(k); ++p) {
            int64_t i = k == m.identity_offset ? p : m.in[m.start[k] + p];
            int64_t o = k == m.identity_offset ? p : m.out[m.start[k] + p];
            for (int ci = 0; ci < cin; ++ci)
                for (int co = 0; co < cout; ++co) dwk[ci * cout + co] += x[i * cin + ci] * dy[o * cout + co];
        }
    }
}

template void sconv_forward_ref<float>(const float*, int, const float*, int, const PairView&, float*);
template void sconv_forward_ref<double>(const double*, int, const double*, int, const PairView&, double*);
template void sconv_backward_input_ref<float>(const float*, int, const float*, int, const PairView&, float*);
template void sconv_backward_input_ref<double>(const double*, int, const double*, int, const PairView&, double*);
template void sconv_backward_weight_ref<float>(const float*, int, const float*, int, const PairView&, float*);
template void sconv_backward_weight_ref<double>(const double*, int, const double*, int, const PairView&,
                                                double*);

#if defined(__AVX512F__)
bool sconv_has_avx512() { return true; }

namespace {

constexpr int kPanel = 64;  // output columns per register panel (4 zmm)

// Rows per register block for a panel of NV zmm: MR*NV accumulators + NV weights + 1 broadcast <= 32.
template <int NV> constexpr int rows_per_block() { return NV == 4 ? 6 : NV == 3 ? 8 : NV == 2 ? 12 : 16; }

inline __m512 load_cols(const float* p, int v, int nv, __mmask16 tail) {
    return v == nv - 1 ? _mm512_maskz_loadu_ps(tail, p + 16 * v) : _mm512_loadu_ps(p + 16 * v);
}
inline void store_cols(float* p, int v, int nv, __mmask16 tail, __m512 a) {
    if (v == nv - 1) _mm512_mask_storeu_ps(p + 16 * v, tail, a);
    else _mm512_storeu_ps(p + 16 * v, a);
}

// y[out[r], panel] (+)= x[in[r], :] . w[:, panel] for MR rows. in/out == nullptr: rows base + r.
template <int NV, int MR>
void gemm_rows(const float* x, int64_t ldx, int cin, const float* w, int64_t ldw, const int32_t* in,
               const int32_t* out, int64_t base, float* y, int64_t ldy, __mmask16 tail, bool add) {
    // A flat accumulator array with unroll pragmas keeps GCC from spilling it every iteration.
    const float* xr[MR];
    float* yr[MR];
#pragma GCC unroll 16
    for (int r = 0; r < MR; ++r) {
        xr[r] = x + (in ? in[r] : base + r) * ldx;
        yr[r] = y + (out ? out[r] : base + r) * ldy;
    }
    __m512 acc[MR * NV];
#pragma GCC unroll 64
    for (int i = 0; i < MR * NV; ++i) acc[i] = _mm512_setzero_ps();
    for (int ci = 0; ci < cin; ++ci) {
        __m512 wv[NV];
#pragma GCC unroll 4
        for (int v = 0; v < NV; ++v) wv[v] = load_cols(w + ci * ldw, v, NV, tail);
#pragma GCC unroll 16
        for (int r = 0; r < MR; ++r) {
            const __m512 b = _mm512_set1_ps(xr[r][ci]);
#pragma GCC unroll 4
            for (int v = 0; v < NV; ++v) acc[r * NV + v] = _mm512_fmadd_ps(b, wv[v], acc[r * NV + v]);
        }
    }
#pragma GCC unroll 16
    for (int r = 0; r < MR; ++r)
#pragma GCC unroll 4
        for (int v = 0; v < NV; ++v) {
            __m512 a = acc[r * NV + v];
            if (add) a = _mm512_add_ps(a, load_cols(yr[r], v, NV, tail));
            store_cols(yr[r], v, NV, tail, a);
        }
}

// Rows [r0, r1) of one offset, one column panel.
template <int NV>
void gemm_range(const float* x, int64_t ldx, int cin, const float* w, int64_t ldw, const int32_t* in,
                const int32_t* out, int64_t r0, int64_t r1, float* y, int64_t ldy, __mmask16 tail, bool add) {
    constexpr int MR = rows_per_block<NV>();
    int64_t r = r0;
    for (; r + MR <= r1; r += MR) {
        // Prefetch the next block's gathered input rows and scattered output rows (one block of
        // compute, ~MR*cin*NV FMAs, hides an L3 / DRAM miss).
        if (in && r + 2 * MR <= r1)
            for (int q = 0; q < MR; ++q) {
                const char* xp = reinterpret_cast<const char*>(x + in[r + MR + q] * ldx);
                const char* yp = reinterpret_cast<const char*>(y + out[r + MR + q] * ldy);
                for (int b = 0; b < cin * 4; b += 64) _mm_prefetch(xp + b, _MM_HINT_T0);
                for (int b = 0; b < NV * 64; b += 64) _mm_prefetch(yp + b, _MM_HINT_T0);
            }
        gemm_rows<NV, MR>(x, ldx, cin, w, ldw, in ? in + r : nullptr, out ? out + r : nullptr, r, y, ldy, tail, add);
    }
    for (; r < r1; ++r)
        gemm_rows<NV, 1>(x, ldx, cin, w, ldw, in ? in + r : nullptr, out ? out + r : nullptr, r, y, ldy, tail, add);
}

using RangeFn = void (*)(const float*, int64_t, int, const float*, int64_t, const int32_t*, const int32_t*,
                         int64_t, int64_t, float*, int64_t, __mmask16, bool);
constexpr RangeFn kRange[4] = {gemm_range<1>, gemm_range<2>, gemm_range<3>, gemm_range<4>};

// y (n_out, cout) = sum over offsets of the pairs' products; w (K, cin, cout). Identity offset first
// (it initialises every row), then offsets in ascending order: a fixed order for every output row.
void run_offsets(const float* x, int cin, const float* w, int cout, const PairView& m, float* y) {
    const int K = m.kernel_volume;
    const int n_panels = (cout + kPanel - 1) / kPanel;
    std::vector<int> order;
    if (m.identity_offset >= 0) order.push_back(m.identity_offset);
    for (int k = 0; k < K; ++k)
        if (k != m.identity_offset) order.push_back(k);
    const bool init_by_identity = m.identity_offset >= 0 && m.n_in == m.n_out;
    if (!init_by_identity) std::memset(y, 0, sizeof(float) * size_t(m.n_out) * size_t(cout));
    constexpr int64_t kRowsPerTask = 96;
#pragma omp parallel
    for (size_t oi = 0; oi < order.size(); ++oi) {
        const int k = order[oi];
        const int64_t n = m.count(k);
        if (n == 0) continue;  // same decision on every thread: no barrier mismatch
        const bool ident = k == m.identity_offset;
        const int32_t* in = ident ? nullptr : m.in + m.start[k];
        const int32_t* out = ident ? nullptr : m.out + m.start[k];
        const bool add = !(ident && init_by_identity);
        const float* wk = w + int64_t(k) * cin * cout;
        const int64_t n_tasks = (n + kRowsPerTask - 1) / kRowsPerTask * n_panels;
#pragma omp for schedule(static)
        for (int64_t t = 0; t < n_tasks; ++t) {
            const int panel = int(t % n_panels);
            const int64_t r0 = (t / n_panels) * kRowsPerTask, r1 = std::min(n, r0 + kRowsPerTask);
            const int c0 = panel * kPanel, nc = std::min(kPanel, cout - c0);
            const int nv = (nc + 15) / 16;
            const __mmask16 tail = nc % 16 == 0 ? __mmask16(0xFFFF) : __mmask16((1u << (nc % 16)) - 1u);
            kRange[nv - 1](x, cin, cin, wk + c0, cout, in, out, r0, r1, y + c0, cout, tail, add);
        }
    }
}

// dw[ci0 .. ci0+MR, panel] (+)= sum_p x[in[p], ci0 + r] * dy[out[p], panel] over n pairs
// (in/out == nullptr: rows base + p). accumulate = false overwrites.
template <int NV, int MR>
void dw_block(const float* x, int cin, int ci0, const float* dy, int cout, int c0, const int32_t* in,
              const int32_t* out, int64_t base, int64_t n, float* dw, __mmask16 tail, bool accumulate) {
    __m512 acc[MR * NV];
#pragma GCC unroll 16
    for (int r = 0; r < MR; ++r)
#pragma GCC unroll 4
        for (int v = 0; v < NV; ++v)
            acc[r * NV + v] = accumulate ? load_cols(dw + int64_t(ci0 + r) * cout + c0, v, NV, tail)
                                         : _mm512_setzero_ps();
    constexpr int64_t kAhead = 8;  // pairs prefetched ahead
    for (int64_t p = 0; p < n; ++p) {
        if (in && p + kAhead < n) {
            _mm_prefetch(reinterpret_cast<const char*>(x + int64_t(in[p + kAhead]) * cin + ci0), _MM_HINT_T0);
            const char* dp = reinterpret_cast<const char*>(dy + int64_t(out[p + kAhead]) * cout + c0);
            for (int b = 0; b < NV * 64; b += 64) _mm_prefetch(dp + b, _MM_HINT_T0);
        }
        const float* xi = x + (in ? int64_t(in[p]) : base + p) * cin + ci0;
        const float* dyr = dy + (out ? int64_t(out[p]) : base + p) * cout + c0;
        __m512 dv[NV];
#pragma GCC unroll 4
        for (int v = 0; v < NV; ++v) dv[v] = load_cols(dyr, v, NV, tail);
#pragma GCC unroll 16
        for (int r = 0; r < MR; ++r) {
            const __m512 b = _mm512_set1_ps(xi[r]);
#pragma GCC unroll 4
            for (int v = 0; v < NV; ++v) acc[r * NV + v] = _mm512_fmadd_ps(b, dv[v], acc[r * NV + v]);
        }
    }
#pragma GCC unroll 16
    for (int r = 0; r < MR; ++r)
#pragma GCC unroll 4
        for (int v = 0; v < NV; ++v) store_cols(dw + int64_t(ci0 + r) * cout + c0, v, NV, tail, acc[r * NV + v]);
}

using DwFn = void (*)(const float*, int, int, const float*, int, int, const int32_t*, const int32_t*, int64_t,
                      int64_t, float*, __mmask16, bool);
// Row-block sizes available per NV (largest first); the C_in tail is decomposed greedily.
constexpr int kDwRows[4][4] = {{12, 4, 2, 1}, {10, 4, 2, 1}, {6, 4, 2, 1}, {6, 4, 2, 1}};
constexpr DwFn kDw[4][4] = {
    {dw_block<1, 12>, dw_block<1, 4>, dw_block<1, 2>, dw_block<1, 1>},
    {dw_block<2, 10>, dw_block<2, 4>, dw_block<2, 2>, dw_block<2, 1>},
    {dw_block<3, 6>, dw_block<3, 4>, dw_block<3, 2>, dw_block<3, 1>},
    {dw_block<4, 6>, dw_block<4, 4>, dw_block<4, 2>, dw_block<4, 1>},
};

}  // namespace

void sconv_forward(const float* x, int cin, const float* w, int cout, const PairView& m, float* y) {
    if (m.n_out == 0 || cout == 0) return;
    if (cin == 0) {
        std::memset(y, 0, sizeof(float) * size_t(m.n_out) * size_t(cout));
        return;
    }
    run_offsets(x, cin, w, cout, m, y);
}

void sconv_backward_input(const float* dy, int cout, const float* w, int cin, const PairView& m, float* dx) {
    if (m.n_in == 0 || cin == 0) return;
    const int K = m.kernel_volume;
    std::vector<float> wt(size_t(K) * cin * cout);  // (K, cout, cin): W[k]^T
    for (int k = 0; k < K; ++k)
        for (int ci = 0; ci < cin; ++ci)
            for (int co = 0; co < cout; ++co)
                wt[(size_t(k) * cout + co) * cin + ci] = w[(size_t(k) * cin + ci) * cout + co];
    PairView t = m;
    std::swap(t.in, t.out);
    std::swap(t.n_in, t.n_out);
    sconv_forward(dy, cout, wt.data(), cin, t, dx);
}

void sconv_backward_weight(const float* x, int cin, const float* dy, int cout, const PairView& m, float* dw) {
    // One task per (offset, 64-column panel). Pairs are taken in chunks small enough that their
    // gathered x and dy rows stay in L1 while every C_in block of the panel consumes them; each
    // dW element sums its offset's pairs in order, so the result is thread-count independent.
    constexpr int64_t kChunkPairs = 48;
    const int K = m.kernel_volume, n_panels = (cout + kPanel - 1) / kPanel;
    if (cin == 0 || cout == 0) return;
#pragma omp parallel for schedule(dynamic, 1)
    for (int t = 0; t < K * n_panels; ++t) {
        const int k = t / n_panels, c0 = (t % n_panels) * kPanel;
        const int nc = std::min(kPanel, cout - c0), nv = (nc + 15) / 16;
        const __mmask16 tail = nc % 16 == 0 ? __mmask16(0xFFFF) : __mmask16((1u << (nc % 16)) - 1u);
        const bool ident = k == m.identity_offset;
        const int64_t n = m.count(k);
        const int32_t* in = ident ? nullptr : m.in + m.start[k];
        const int32_t* out = ident ? nullptr : m.out + m.start[k];
        float* dwk = dw + int64_t(k) * cin * cout;
        for (int64_t p0 = 0; p0 == 0 || p0 < n; p0 += kChunkPairs) {
            const int64_t len = std::min(kChunkPairs, n - p0);
            for (int ci0 = 0, f = 0; ci0 < cin;) {
                while (ci0 + kDwRows[nv - 1][f] > cin) ++f;
                kDw[nv - 1][f](x, cin, ci0, dy, cout, c0, in ? in + p0 : nullptr, out ? out + p0 : nullptr, p0,
                               std::max<int64_t>(len, 0), dwk, tail, p0 > 0);
                ci0 += kDwRows[nv - 1][f];
            }
        }
    }
}

#else  // no AVX-512: the fast entry points run the reference loops

bool sconv_has_avx512() { return false; }
void sconv_forward(const float* x, int cin, const float* w, int cout, const PairView& m, float* y) {
    sconv_forward_ref(x, cin, w, cout, m, y);
}
void sconv_backward_input(const float* dy, int cout, const float* w, int cin, const PairView& m, float* dx) {
    sconv_backward_input_ref(dy, cout, w, cin, m, dx);
}
void sconv_backward_weight(const float* x, int cin, const float* dy, int cout, const PairView& m, float* dw) {
    sconv_backward_weight_ref(x, cin, dy, cout, m, dw);
}

#endif

}  // namespace lsf::sparse
