// Training batch normalisation + ReLU on oneDNN's nChw16c activation layout, (N, C / 16, HW, 16):
// for one 16-channel block, the HW x 16 values of each image are BatchNorm1d's (rows, 16) case, so
// the loops vectorise across the 16 channels of a block. Statistics (two passes) and gradient sums
// accumulate in double, one thread per channel block, in a fixed order: the same result for any
// thread count. The ReLU mask of the backward is taken from the saved output (y > 0).
// Formulas as lib/kernels/norm_softmax_dropout.h (bn_stats, bn_apply, bn_grad_sums,
// bn_backward_input); used by conv_bn_relu_train_onednn.cpp and tested through it against the NCHW ops.
#pragma once
#include <algorithm>
#include <cstdint>
#include <vector>

namespace lsf::kernels {

constexpr int64_t kBlk = 16;

// Sums f(n, cb, p, j) over n and p for every channel cb * 16 + j into out (C = CB * 16).
template <class F> void block_sums(int64_t N, int64_t CB, int64_t HW, double* out, F f) {
#pragma omp parallel for schedule(static)
    for (int64_t cb = 0; cb < CB; ++cb) {
        double acc[kBlk] = {0};
        for (int64_t n = 0; n < N; ++n)
            for (int64_t p = 0; p < HW; ++p)
#pragma omp simd
                for (int64_t j = 0; j < kBlk; ++j) acc[j] += f(((n * CB + cb) * HW + p) * kBlk + j, cb * kBlk + j);
        for (int64_t j = 0; j < kBlk; ++j) out[cb * kBlk + j] = acc[j];
    }
}

// Per-channel mean and biased variance.
inline void bn_stats_blocked(const float* x, int64_t N, int64_t CB, int64_t HW, double* mean, double* var) {
    const double M = double(N * HW);
    block_sums(N, CB, HW, mean, [x](int64_t i, int64_t) { return double(x[i]); });
    for (int64_t c = 0; c < CB * kBlk; ++c) mean[c] /= M;
    block_sums(N, CB, HW, var, [x, mean](int64_t i, int64_t c) {
        const double d = double(x[i]) - mean[c];
        return d * d;
    });
    for (int64_t c = 0; c < CB * kBlk; ++c) var[c] /= M;
}

// y = max(x * scale[c] + shift[c], 0).
inline void bn_relu_apply_blocked(const float* x, float* y, int64_t N, int64_t CB, int64_t HW, const float* scale,
                                  const float* shift) {
#pragma omp parallel for collapse(2) schedule(static)
    for (int64_t nc = 0; nc < N * CB; ++nc)
        for (int64_t p = 0; p < HW; ++p) {
            const int64_t cb = nc % CB, i = (nc * HW + p) * kBlk;
#pragma omp simd
            for (int64_t j = 0; j < kBlk; ++j)
                y[i + j] = std::max(x[i + j] * scale[cb * kBlk + j] + shift[cb * kBlk + j], 0.f);
        }
}

// Backward of y = relu(bn(x)) for the gradient g of y: sum_g = sum of g [y > 0] (= d beta) and
// sum_gxhat = sum of g [y > 0] xhat (= d gamma) per channel (one thread per block, fixed order),
// then dx = a g [y > 0] + b x + c with the coefficients of bn_backward_input
// (lib/kernels/norm_softmax_dropout.h).
inline void bn_relu_backward_blocked(const float* g, const float* y, const float* x, float* dx, int64_t N,
                                     int64_t CB, int64_t HW, const double* mean, const double* invstd,
                                     const float* gamma, double* sum_g, double* sum_gxhat) {
    const int64_t C = CB * kBlk;
    const double M = double(N * HW);
    // Both sums in one pass; the mask as a 0 / 1 factor (gradients are finite: a NaN loss stops training).
#pragma omp parallel for schedule(static)
    for (int64_t cb = 0; cb < CB; ++cb) {
        double sg[kBlk] = {0}, sgx[kBlk] = {0};
        const double* m = mean + cb * kBlk;
        for (int64_t n = 0; n < N; ++n)
            for (int64_t p = 0; p < HW; ++p) {
                const int64_t i = ((n * CB + cb) * HW + p) * kBlk;
#pragma omp simd
                for (int64_t j = 0; j < kBlk; ++j) {
                    const float gm = g[i + j] * float(y[i + j] > 0.f);  // a select here would not vectorise
                    sg[j] += double(gm);
                    sgx[j] += double(gm) * (double(x[i + j]) - m[j]);
                }
            }
        for (int64_t j = 0; j < kBlk; ++j) sum_g[cb * kBlk + j] = sg[j], sum_gxhat[cb * kBlk + j] = sgx[j];
    }
    std::vector<float> a(size_t(C), 0.f), b(size_t(C), 0.f), cc(size_t(C), 0.f);
    for (int64_t c = 0; c < C; ++c) {
        sum_gxhat[c] *= invstd[c];
        const double k = double(gamma[c]) * invstd[c], kb = -k * invstd[c] * sum_gxhat[c] / M;
        a[size_t(c)] = float(k), b[size_t(c)] = float(kb), cc[size_t(c)] = float(-k * sum_g[c] / M - kb * mean[c]);
    }
    const float *pa = a.data(), *pb = b.data(), *pc = cc.data();
#pragma omp parallel for collapse(2) schedule(static)
    for (int64_t nc = 0; nc < N * CB; ++nc)
        for (int64_t p = 0; p < HW; ++p) {
            const int64_t c0 = (nc % CB) * kBlk, i = (nc * HW + p) * kBlk;
#pragma omp simd
            for (int64_t j = 0; j < kBlk; ++j) {
                const float gm = g[i + j] * float(y[i + j] > 0.f);
                dx[i + j] = pa[c0 + j] * gm + pb[c0 + j] * x[i + j] + pc[c0 + j];
            }
        }
}

}  // namespace lsf::kernels
