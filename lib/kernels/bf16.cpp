// bf16.h: the array conversions. The fast path is AVX-512F/BW integer arithmetic (the reference's
// bit operations, 16 lanes at a time), not vcvtneps2bf16: that instruction flushes denormal inputs
// to zero, so it would differ from the reference; the conversion is memory-bound either way.
#include "lib/kernels/bf16.h"

#include <algorithm>


#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace lsf::kernels {
namespace {

#if defined(__x86_64__)
__attribute__((target("avx512f,avx512bw"))) void to_bf16_avx512(const float* x, bf16_t* y, int64_t n) {
    const __m512i abs_mask = _mm512_set1_epi32(0x7fffffff), inf = _mm512_set1_epi32(0x7f800000);
    const __m512i round = _mm512_set1_epi32(0x7fff), one = _mm512_set1_epi32(1), quiet = _mm512_set1_epi32(0x0040);
    int64_t i = 0;
    for (; i + 16 <= n; i += 16) {
        const __m512i u = _mm512_castps_si512(_mm512_loadu_ps(x + i));
        const __mmask16 nan = _mm512_cmpgt_epu32_mask(_mm512_and_si512(u, abs_mask), inf);
        const __m512i lsb = _mm512_and_si512(_mm512_srli_epi32(u, 16), one);
        __m512i r = _mm512_srli_epi32(_mm512_add_epi32(u, _mm512_add_epi32(round, lsb)), 16);
        r = _mm512_mask_mov_epi32(r, nan, _mm512_or_si512(_mm512_srli_epi32(u, 16), quiet));
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(y + i), _mm512_cvtepi32_epi16(r));
    }
    for (; i < n; ++i) y[i] = f32_to_bf16_ref(x[i]);
}

__attribute__((target("avx512f,avx512bw"))) void to_f32_avx512(const bf16_t* x, float* y, int64_t n) {
    int64_t i = 0;
    for (; i + 16 <= n; i += 16) {
        const __m512i h = _mm512_cvtepu16_epi32(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(x + i)));
        _mm512_storeu_si512(y + i, _mm512_slli_epi32(h, 16));
    }
    for (; i < n; ++i) y[i] = bf16_to_f32(x[i]);
}

bool has_avx512bw() {
    static const bool ok = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw");
    return ok;
}
#endif

template <class F> void chunked(int64_t n, F f) {
    const int64_t chunk = 1 << 16;
    if (n <= chunk) return f(int64_t(0), n);
#pragma omp parallel for schedule(static)
    for (int64_t c = 0; c < (n + chunk - 1) / chunk; ++c) f(c * chunk, std::min(n, (c + 1) * chunk) - c * chunk);
}

}  // namespace

void f32_to_bf16(const float* x, bf16_t* y, int64_t n) {
    chunked(n, [&](int64_t o, int64_t m) {
#if defined(__x86_64__)
        if (has_avx512bw()) return to_bf16_avx512(x + o, y + o, m);
#endif
        for (int64_t i = 0; i < m; ++i) y[o + i] = f32_to_bf16_ref(x[o + i]);
    });
}

void bf16_to_f32(const bf16_t* x, float* y, int64_t n) {
    chunked(n, [&](int64_t o, int64_t m) {
#if defined(__x86_64__)
        if (has_avx512bw()) return to_f32_avx512(x + o, y + o, m);
#endif
        for (int64_t i = 0; i < m; ++i) y[o + i] = bf16_to_f32(x[o + i]);
    });
}

}  // namespace lsf::kernels
