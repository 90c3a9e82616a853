// The FMA micro-kernel behind fma_peak.h. Ten accumulators hide the 4-cycle FMA latency on two
// FMA ports; the multiplier is just below 1 so the values stay finite and never denormal.
#include "apps/bench/fma_peak.h"

#include <chrono>
#include <cstdint>

#if defined(__AVX512F__) || defined(__AVX2__)
#include <immintrin.h>
#endif
#ifdef _OPENMP
#include <omp.h>
#endif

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

}  // namespace

// Each thread runs chunks of FMA chains until its own clock passes `seconds`; the aggregate is the
// sum of the per-thread rates (no barrier per chunk, so one descheduled thread does not stall the other).
double fma_peak_gflops(double seconds) {
    using clock = std::chrono::steady_clock;
    double total = 0;
#pragma omp parallel reduction(+ : total)
    {
        fma_chains(1 << 16);  // wake the wide units
        const auto t0 = clock::now();
        double flops = 0, elapsed = 0;
        while (elapsed < seconds) {
            flops += fma_chains(1 << 18);
            elapsed = std::chrono::duration<double>(clock::now() - t0).count();
        }
        total += flops / elapsed * 1e-9;
    }
    return total;
}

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
