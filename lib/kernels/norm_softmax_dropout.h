// Raw kernels for the neural-network primitives: softmax / log-softmax over the middle axis of
// (outer, n, inner), seeded dropout, batch-norm statistics / apply / backward, cross-entropy rows.
// Every output is written by one thread and every sum runs in a fixed order (per channel, per
// column), so results do not depend on the thread count. Batch-norm sums accumulate in double;
// the (rows, C) layout of BatchNorm1d on point/voxel features has channel-vectorised loops.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace lsf::kernels {

// y = softmax (or log_softmax) of x along n; columns (o, i) are independent.
template <class T> void softmax_mid(const T* x, T* y, int64_t outer, int64_t n, int64_t inner, bool log_out) {
#pragma omp parallel for schedule(static) if (outer * n * inner > 32768)
    for (int64_t c = 0; c < outer * inner; ++c) {
        const int64_t base = (c / inner) * n * inner + c % inner;
        T m = x[base];
        for (int64_t j = 1; j < n; ++j) m = std::max(m, x[base + j * inner]);
        T s = 0;
        for (int64_t j = 0; j < n; ++j) s += std::exp(x[base + j * inner] - m);
        // Shift by the max only (never by m + log s, which loses digits when |x| is large).
        const T ls = std::log(s), inv = T(1) / s;
        for (int64_t j = 0; j < n; ++j) {
            const T v = x[base + j * inner] - m;
            y[base + j * inner] = log_out ? v - ls : std::exp(v) * inv;
        }
    }
}

// Backward of softmax_mid given its output y: softmax dx = y (g - sum g y); log dx = g - e^y sum g.
template <class T>
void softmax_mid_backward(const T* g, const T* y, T* dx, int64_t outer, int64_t n, int64_t inner, bool log_out) {
#pragma omp parallel for schedule(static) if (outer * n * inner > 32768)
    for (int64_t c = 0; c < outer * inner; ++c) {
        const int64_t base = (c / inner) * n * inner + c % inner;
        T s = 0;
        for (int64_t j = 0; j < n; ++j) s += log_out ? g[base + j * inner] : g[base + j * inner] * y[base + j * inner];
        for (int64_t j = 0; j < n; ++j) {
            const int64_t k = base + j * inner;
            dx[k] = log_out ? g[k] - std::exp(y[k]) * s : y[k] * (g[k] - s);
        }
    }
}

// A counter-based uniform in [0, 1) from (seed, i): splitmix64, independent of the thread count.
inline double uniform_hash(uint64_t seed, uint64_t i) {
    uint64_t z = seed + 0x9E3779B97F4A7C15ull * (i + 1);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return double(z >> 11) * (1.0 / 9007199254740992.0);
}

// keep[i] = (u(seed, i) >= p); y[i] = keep ? x[i] / (1 - p) : 0.
template <class T> void dropout_forward(const T* x, T* y, uint8_t* keep, int64_t n, double p, uint64_t seed) {
    const T scale = T(1.0 / (1.0 - p));
#pragma omp parallel for schedule(static) if (n > 32768)
    for (int64_t i = 0; i < n; ++i) {
        keep[i] = uniform_hash(seed, uint64_t(i)) >= p;
        y[i] = keep[i] ? x[i] * scale : T(0);
    }
}

template <class T> void dropout_backward(const T* g, const uint8_t* keep, T* dx, int64_t n, double p) {
    const T scale = T(1.0 / (1.0 - p));
#pragma omp parallel for schedule(static) if (n > 32768)
    for (int64_t i = 0; i < n; ++i) dx[i] = keep[i] ? g[i] * scale : T(0);
}

// Sums over a contiguous row in 32 fixed lanes of double, combined in a fixed order: vectorisable,
// and the same result for any thread count (a row is always summed by one thread).
template <class T, class F> double lane_sum(int64_t n, F term) {
    constexpr int L = 32;
    double acc[L] = {0};
    int64_t i = 0;
    for (; i + L <= n; i += L)
        for (int j = 0; j < L; ++j) acc[j] += term(i + j);
    for (int j = 0; i < n; ++i, ++j) acc[j] += term(i);
    double s = 0;
    for (int j = 0; j < L; ++j) s += acc[j];
    return s;
}

// Per-channel mean and biased variance of x (outer, C, inner), two passes in double.
// The (rows, C) case of BatchNorm1d (inner = 1): per channel, sum f(row, c) over rows in row order,
// vectorised across a block of 16 channels (one thread per block: thread-count independent).
template <class F> void column_sums(int64_t rows, int64_t C, double* out, F f) {
#pragma omp parallel for schedule(static) if (rows * C > 32768)
    for (int64_t c0 = 0; c0 < C; c0 += 16) {
        const int64_t n = std::min<int64_t>(16, C - c0);
        double acc[16] = {0};
        for (int64_t o = 0; o < rows; ++o)
            for (int64_t j = 0; j < n; ++j) acc[j] += f(o, c0 + j);
        for (int64_t j = 0; j < n; ++j) out[c0 + j] = acc[j];
    }
}

template <class T>
void bn_stats(const T* x, int64_t outer, int64_t C, int64_t inner, double* mean, double* var) {
    const double count = double(outer * inner);
    if (inner == 1) {
        column_sums(outer, C, mean, [x, C](int64_t o, int64_t c) { return double(x[o * C + c]); });
        for (int64_t c = 0; c < C; ++c) mean[c] /= count;
        column_sums(outer, C, var, [x, C, mean](int64_t o, int64_t c) {
            const double d = double(x[o * C + c]) - mean[c];
            return d * d;
        });
        for (int64_t c = 0; c < C; ++c) var[c] /= count;
        return;
    }
#pragma omp parallel for schedule(static) if (outer * C * inner > 32768)
    for (int64_t c = 0; c < C; ++c) {
        double s = 0;
        for (int64_t o = 0; o < outer; ++o) {
            const T* p = x + (o * C + c) * inner;
            s += lane_sum<T>(inner, [p](int64_t i) { return double(p[i]); });
        }
        const double m = s / count;
        double v = 0;
        for (int64_t o = 0; o < outer; ++o) {
            const T* p = x + (o * C + c) * inner;
            v += lane_sum<T>(inner, [p, m](int64_t i) { return (double(p[i]) - m) * (double(p[i]) - m); });
        }
        mean[c] = m;
        var[c] = v / count;
    }
}

// The running estimates after one training batch with M values per channel, in PyTorch's
// convention: new = (1 - momentum) old + momentum batch, with the unbiased variance (M / (M - 1)).
// The one copy of this rule: the batch_norm op and nn::BatchNorm::track_batch (fused kernels) call it.
template <class T>
void bn_update_running(T* running_mean, T* running_var, const double* mean, const double* var, int64_t C, int64_t M,
                       double momentum) {
    for (int64_t c = 0; c < C; ++c) {
        running_mean[c] = T((1 - momentum) * double(running_mean[c]) + momentum * mean[c]);
        running_var[c] = T((1 - momentum) * double(running_var[c]) + momentum * var[c] * double(M) / double(M - 1));
    }
}

// y = x * scale[c] + shift[c] (optionally followed by ReLU), over (outer, C, inner).
template <class T>
void bn_apply(const T* x, T* y, int64_t outer, int64_t C, int64_t inner, const double* scale, const double* shift,
              bool relu) {
    if (inner == 1) {  // (rows, C): vectorise across channels
#pragma omp parallel for schedule(static) if (outer * C > 32768)
        for (int64_t o = 0; o < outer; ++o)
            for (int64_t c = 0; c < C; ++c) {
                const T v = x[o * C + c] * T(scale[c]) + T(shift[c]);
                y[o * C + c] = relu ? std::max(v, T(0)) : v;
            }
        return;
    }
#pragma omp parallel for schedule(static) if (outer * C * inner > 32768)
    for (int64_t r = 0; r < outer * C; ++r) {
        const T a = T(scale[r % C]), b = T(shift[r % C]);
        const T* p = x + r * inner;
        T* q = y + r * inner;
        if (relu)
            for (int64_t i = 0; i < inner; ++i) q[i] = std::max(p[i] * a + b, T(0));
        else
            for (int64_t i = 0; i < inner; ++i) q[i] = p[i] * a + b;
    }
}

// Per-channel sums of g and g * xhat, xhat = (x - mean) * invstd.
template <class T>
void bn_grad_sums(const T* g, const T* x, int64_t outer, int64_t C, int64_t inner, const double* mean,
                  const double* invstd, double* sum_g, double* sum_gxhat) {
    if (inner == 1) {
        column_sums(outer, C, sum_g, [g, C](int64_t o, int64_t c) { return double(g[o * C + c]); });
        column_sums(outer, C, sum_gxhat, [g, x, C, mean](int64_t o, int64_t c) {
            return double(g[o * C + c]) * (double(x[o * C + c]) - mean[c]);
        });
        for (int64_t c = 0; c < C; ++c) sum_gxhat[c] *= invstd[c];
        return;
    }
#pragma omp parallel for schedule(static) if (outer * C * inner > 32768)
    for (int64_t c = 0; c < C; ++c) {
        double sg = 0, sgx = 0;
        const double m = mean[c];
        for (int64_t o = 0; o < outer; ++o) {
            const T* pg = g + (o * C + c) * inner;
            const T* px = x + (o * C + c) * inner;
            sg += lane_sum<T>(inner, [pg](int64_t i) { return double(pg[i]); });
            sgx += lane_sum<T>(inner, [pg, px, m](int64_t i) { return double(pg[i]) * (double(px[i]) - m); });
        }
        sum_g[c] = sg;
        sum_gxhat[c] = sgx * invstd[c];
    }
}

// dx for batch statistics: gamma invstd (g - sum_g / M - xhat sum_gxhat / M), M = outer * inner,
// written per channel as dx = a g + b x + c with a, b, c computed in double.
// For running statistics (eval) the mean terms vanish: dx = gamma invstd g.
template <class T>
void bn_backward_input(const T* g, const T* x, T* dx, int64_t outer, int64_t C, int64_t inner, const double* mean,
                       const double* invstd, const double* gamma, const double* sum_g, const double* sum_gxhat,
                       bool batch_stats) {
    const double M = double(outer * inner);
    const size_t nc = static_cast<size_t>(C);
    std::vector<T> a(nc), b(nc), cc(nc);  // per-channel coefficients
    for (int64_t c = 0; c < C; ++c) {
        const double k = gamma[c] * invstd[c];
        const double kb = batch_stats ? -k * invstd[c] * sum_gxhat[c] / M : 0.0;
        a[size_t(c)] = T(k);
        b[size_t(c)] = T(kb);
        cc[size_t(c)] = T(batch_stats ? -k * sum_g[c] / M - kb * mean[c] : 0.0);
    }
    const T *pa = a.data(), *pb = b.data(), *pc = cc.data();
    if (inner == 1) {  // (rows, C): vectorise across channels
#pragma omp parallel for schedule(static) if (outer * C > 32768)
        for (int64_t o = 0; o < outer; ++o)
            for (int64_t c = 0; c < C; ++c) dx[o * C + c] = pa[c] * g[o * C + c] + pb[c] * x[o * C + c] + pc[c];
        return;
    }
#pragma omp parallel for schedule(static) if (outer * C * inner > 32768)
    for (int64_t r = 0; r < outer * C; ++r) {
        const int64_t c = r % C;
        const T* pg = g + r * inner;
        const T* px = x + r * inner;
        T* q = dx + r * inner;
        for (int64_t i = 0; i < inner; ++i) q[i] = pa[c] * pg[i] + pb[c] * px[i] + pc[c];
    }
}

// Cross-entropy rows: logits (N, K), target (N) -> loss (N) = logsumexp - logits[t]; rows with a
// negative target are ignored (loss 0). prob (N, K) receives the softmax for the backward pass.
template <class T> void cross_entropy_rows(const T* x, const int64_t* t, T* loss, T* prob, int64_t N, int64_t K) {
#pragma omp parallel for schedule(static) if (N * K > 32768)
    for (int64_t r = 0; r < N; ++r) {
        const T* p = x + r * K;
        T m = p[0];
        for (int64_t k = 1; k < K; ++k) m = std::max(m, p[k]);
        T s = 0;
        for (int64_t k = 0; k < K; ++k) s += std::exp(p[k] - m);
        const T inv = T(1) / s;
        for (int64_t k = 0; k < K; ++k) prob[r * K + k] = std::exp(p[k] - m) * inv;
        loss[r] = t[r] < 0 ? T(0) : std::log(s) - (p[t[r]] - m);
    }
}

// d logits = g[r] (prob - onehot(t)), zero for ignored rows.
template <class T>
void cross_entropy_backward(const T* g, const T* prob, const int64_t* t, T* dx, int64_t N, int64_t K) {
#pragma omp parallel for schedule(static) if (N * K > 32768)
    for (int64_t r = 0; r < N; ++r)
        for (int64_t k = 0; k < K; ++k)
            dx[r * K + k] = t[r] < 0 ? T(0) : g[r] * (prob[r * K + k] - (k == t[r] ? T(1) : T(0)));
}

}  // namespace lsf::kernels
