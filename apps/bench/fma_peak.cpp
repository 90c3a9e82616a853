// The FMA micro-kernel behind fma_peak.h. Ten accumulators hide the 4-cycle FMA latency on two
// FMA ports; the multiplier is just below 1 so the values stay finite and never denormal.
#include "apps/bench/fma_peak.h"

#include <chrono>
#include <cstdint>

#if defined(__x86_64__)
#include <immintrin.h>
#endif
#ifdef _OPENMP
#include <omp.h>
#endif

#include "lib/core/cpu_features.h"

namespace lsf::bench {
namespace {

thread_local volatile float g_sink = 0;  // keeps the chains observable (one per thread: no race)

// Runs `iters` steps of 10 FMA chains; returns the flops done by this thread.
double fma_chains(int64_t iters) {
#if defined(__AVX512F__)
    __m512 a[10];
    for (int k = 0; k < 10; ++k) a[k] = _mm512_set1_ps(float(k));
    const __m512 m = _mm512_set1_ps(0.9999999f), c = _mm512_set1_ps(1e-7f);
    for (int64_t i = 0; i < iters; ++i)
        for (int k = 0; k < 10; ++k) a[k] = _mm512_fmadd_ps(a[k], m, c);
    __m512 s = a[0];
    for (int k = 1; k < 10; ++k) s = _mm512_add_ps(s, a[k]);
    g_sink = g_sink + _mm512_reduce_add_ps(s);
    return double(iters) * 10 * 16 * 2;
#elif defined(__AVX2__) && defined(__FMA__)
    __m256 a[10];
    for (int k = 0; k < 10; ++k) a[k] = _mm256_set1_ps(float(k));
    const __m256 m = _mm256_set1_ps(0.9999999f), c = _mm256_set1_ps(1e-7f);
    for (int64_t i = 0; i < iters; ++i)
        for (int k = 0; k < 10; ++k) a[k] = _mm256_fmadd_ps(a[k], m, c);
    float out[8];
    __m256 s = a[0];
    for (int k = 1; k < 10; ++k) s = _mm256_add_ps(s, a[k]);
    _mm256_storeu_ps(out, s);
    g_sink = g_sink + out[0];
    return double(iters) * 10 * 8 * 2;
#else
    float a[10];
    for (int k = 0; k < 10; ++k) a[k] = float(k);
    for (int64_t i = 0; i < iters; ++i)
        for (int k = 0; k < 10; ++k) a[k] = a[k] * 0.9999999f + 1e-7f;
    float s = 0;
    for (int k = 0; k < 10; ++k) s += a[k];
    g_sink = g_sink + s;
    return double(iters) * 10 * 2;
#endif
}

#if defined(__x86_64__)
// `iters` steps of 12 vdpbf16ps chains (acc += 1.0 * 2^-20 twice per lane: finite for 2^40 steps).
__attribute__((target("avx512f,avx512bf16"))) double bf16_chains(int64_t iters) {
    __m512 a[12];
    for (int k = 0; k < 12; ++k) a[k] = _mm512_set1_ps(float(k));
    const __m512bh one = (__m512bh)_mm512_set1_epi16(0x3f80), tiny = (__m512bh)_mm512_set1_epi16(0x3580);
    for (int64_t i = 0; i < iters; ++i)
        for (int k = 0; k < 12; ++k) a[k] = _mm512_dpbf16_ps(a[k], one, tiny);
    __m512 s = a[0];
    for (int k = 1; k < 12; ++k) s = _mm512_add_ps(s, a[k]);
    g_sink = g_sink + _mm512_reduce_add_ps(s);
    return double(iters) * 12 * 64;
}

// `iters` steps of 12 vpdpbusd chains (u8 x s8, 4 products summed into each of 16 s32 lanes per
// instruction = 64 multiply-adds = 128 OP; acc += 4 per lane and step, wrapping harmlessly).
__attribute__((target("avx512f,avx512vnni"))) double vnni_chains(int64_t iters) {
    __m512i a[12];
    for (int k = 0; k < 12; ++k) a[k] = _mm512_set1_epi32(k);
    const __m512i u = _mm512_set1_epi8(1), w = _mm512_set1_epi8(1);
    for (int64_t i = 0; i < iters; ++i)
        for (int k = 0; k < 12; ++k) a[k] = _mm512_dpbusd_epi32(a[k], u, w);
    __m512i s = a[0];
    for (int k = 1; k < 12; ++k) s = _mm512_add_epi32(s, a[k]);
    g_sink = g_sink + float(_mm512_reduce_add_epi32(s));
    return double(iters) * 12 * 128;
}
#endif

// Every thread runs chunks of `chains` until its own clock passes `seconds`; the sum of the rates.
template <class Chains> double per_thread_rate(double seconds, Chains chains) {
    using clock = std::chrono::steady_clock;
    double total = 0;
#pragma omp parallel reduction(+ : total)
    {
        chains(1 << 16);  // wake the wide units
        const auto t0 = clock::now();
        double flops = 0, elapsed = 0;
        while (elapsed < seconds) {
            flops += chains(1 << 18);
            elapsed = std::chrono::duration<double>(clock::now() - t0).count();
        }
        total += flops / elapsed * 1e-9;
    }
    return total;
}

}  // namespace

double bf16_dot_peak_gflops(double seconds) {
#if defined(__x86_64__)
    if (!cpu_has_avx512_bf16()) return 0;
    return per_thread_rate(seconds, bf16_chains);
#else
    (void)seconds;
    return 0;
#endif
}

double vnni_dot_peak_gops(double seconds) {
#if defined(__x86_64__)
    if (!cpu_has_avx512_vnni()) return 0;
    return per_thread_rate(seconds, vnni_chains);
#else
    (void)seconds;
    return 0;
#endif
}

// Each thread runs chunks of FMA chains until its own clock passes `seconds`; the aggregate is the
// sum of the per-thread rates (no barrier per chunk, so one descheduled thread does not stall the other).
double fma_peak_gflops(double seconds) { return per_thread_rate(seconds, fma_chains); }

const char* fma_peak_isa() {
#if defined(__AVX512F__)
    return "avx512f zmm";
#elif defined(__AVX2__) && defined(__FMA__)
    return "avx2 ymm";
#else
    return "scalar";
#endif
}

}  // namespace lsf::bench
