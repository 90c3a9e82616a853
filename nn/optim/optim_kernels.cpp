// Optimizer kernels (see optim_kernels.h): plain loops, OpenMP over elements or fixed blocks.
#include "nn/optim/optim_kernels.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <vector>

namespace lsf::nn::kernels {

void sgd_step(float* p, const float* g, float* buf, int64_t n, float lr, float momentum, float wd, bool nesterov,
              bool first) {
#pragma omp parallel for schedule(static) if (n > 65536)
    for (int64_t i = 0; i < n; ++i) {
        float d = g[i] + wd * p[i];
        if (momentum != 0.0f) {
            buf[i] = first ? d : momentum * buf[i] + d;
            d = nesterov ? d + momentum * buf[i] : buf[i];
        }
        p[i] -= lr * d;
    }
}

void adam_step(float* p, const float* g, float* m, float* v, int64_t n, const AdamScalars& s) {
    // Chunks of 2048: the moment updates vectorise as a plain loop; the square root goes through
    // Eigen's packet sqrt (std::sqrt's errno semantics stop GCC from vectorising it in the loop).
    // Every operation is a correctly rounded IEEE op, so the result equals the scalar formula.
    constexpr int64_t kChunk = 2048;
    const int64_t chunks = (n + kChunk - 1) / kChunk;
#pragma omp parallel for schedule(static) if (n > 65536)
    for (int64_t c = 0; c < chunks; ++c) {
        const int64_t lo = c * kChunk, len = std::min(kChunk, n - lo);
        alignas(64) float denom[kChunk];
        for (int64_t i = lo; i < lo + len; ++i) {
            const float pi = p[i] * s.decay;
            const float gi = g[i] + s.l2 * pi;
            m[i] = s.beta1 * m[i] + (1.0f - s.beta1) * gi;
            v[i] = s.beta2 * v[i] + (1.0f - s.beta2) * gi * gi;
            p[i] = pi;
        }
        Eigen::Map<Eigen::ArrayXf>(denom, len) =
            Eigen::Map<const Eigen::ArrayXf>(v + lo, len).sqrt() / s.bc2_sqrt + s.eps;
        for (int64_t i = 0; i < len; ++i) p[lo + i] -= s.step_size * (m[lo + i] / denom[i]);
    }
}

double sum_squares(const float* x, int64_t n) {
    constexpr int64_t kBlock = 4096;
    const int64_t blocks = (n + kBlock - 1) / kBlock;
    std::vector<double> partial(size_t(blocks > 0 ? blocks : 0), 0.0);
#pragma omp parallel for schedule(static) if (n > 65536)
    for (int64_t b = 0; b < blocks; ++b) {
        // 8 interleaved accumulators in a fixed order: independent dependency chains (and SIMD
        // lanes) without making the result depend on anything but n.
        double acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
        const int64_t lo = b * kBlock, end = std::min(n, lo + kBlock);
        int64_t i = lo;
        for (; i + 8 <= end; i += 8)
            for (int k = 0; k < 8; ++k) acc[k] += double(x[i + k]) * double(x[i + k]);
        for (; i < end; ++i) acc[0] += double(x[i]) * double(x[i]);
        partial[size_t(b)] = ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
    }
    double total = 0.0;
    for (double s : partial) total += s;
    return total;
}

void scale(float* x, int64_t n, float s) {
#pragma omp parallel for schedule(static) if (n > 65536)
    for (int64_t i = 0; i < n; ++i) x[i] *= s;
}

}  // namespace lsf::nn::kernels
