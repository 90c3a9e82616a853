// Feature-matrix kernels (see feature_kernels.h).
#include "lib/sparse/feature_kernels.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

namespace lsf::sparse {
namespace {

constexpr int64_t kRows = 512;  // reduction chunk (fixed, so sums do not depend on the thread count)

// out[j] = sum_i f(i, j) over rows, per column, f returning double; chunked and ordered.
template <class F> void chunked_column_sum(int64_t n, int c, F f, double* out) {
    const int64_t n_chunks = (n + kRows - 1) / kRows;
    std::vector<double> part(size_t(n_chunks) * c, 0.0);
#pragma omp parallel for schedule(static) if (n > 4 * kRows)
    for (int64_t ch = 0; ch < n_chunks; ++ch) {
        double* p = &part[size_t(ch) * c];
        for (int64_t i = ch * kRows; i < std::min(n, (ch + 1) * kRows); ++i)
            for (int j = 0; j < c; ++j) p[j] += f(i, j);
    }
    std::fill(out, out + c, 0.0);
    for (int64_t ch = 0; ch < n_chunks; ++ch)
        for (int j = 0; j < c; ++j) out[j] += part[size_t(ch) * c + j];
}

}  // namespace

template <class T> void column_sum(const T* x, int64_t n, int c, T* out) {
    std::vector<double> s(static_cast<size_t>(c));
    chunked_column_sum(n, c, [&](int64_t i, int j) { return double(x[i * c + j]); }, s.data());
    for (int j = 0; j < c; ++j) out[j] = T(s[size_t(j)]);
}

template <class T>
void bn_relu_forward(const T* x, int64_t n, int c, const T* gamma, const T* beta, T* running_mean,
                     T* running_var, bool training, double momentum, double eps, T* mean, T* invstd, T* y) {
    if (training) {
        std::vector<double> mu(static_cast<size_t>(c)), var(static_cast<size_t>(c));
        chunked_column_sum(n, c, [&](int64_t i, int j) { return double(x[i * c + j]); }, mu.data());
        for (int j = 0; j < c; ++j) mu[size_t(j)] /= double(std::max<int64_t>(n, 1));
        chunked_column_sum(n, c, [&](int64_t i, int j) {
            double d = double(x[i * c + j]) - mu[size_t(j)];
            return d * d;
        }, var.data());
        for (int j = 0; j < c; ++j) {
            double v = var[size_t(j)] / double(std::max<int64_t>(n, 1));
            mean[j] = T(mu[size_t(j)]);
            invstd[j] = T(1.0 / std::sqrt(v + eps));
            if (running_mean && n > 0) {
                double unbiased = n > 1 ? var[size_t(j)] / double(n - 1) : v;
                running_mean[j] = T((1.0 - momentum) * double(running_mean[j]) + momentum * mu[size_t(j)]);
                running_var[j] = T((1.0 - momentum) * double(running_var[j]) + momentum * unbiased);
            }
        }
    } else {
        for (int j = 0; j < c; ++j) {
            mean[j] = running_mean[j];
            invstd[j] = T(1.0 / std::sqrt(double(running_var[j]) + eps));
        }
    }
#pragma omp parallel for schedule(static) if (n > 4096)
    for (int64_t i = 0; i < n; ++i)
        for (int j = 0; j < c; ++j) {
            T v = gamma[j] * (x[i * c + j] - mean[j]) * invstd[j] + beta[j];
            y[i * c + j] = v > T(0) ? v : T(0);
        }
}

template <class T>
void bn_relu_backward(const T* x, const T* y, const T* dy, int64_t n, int c, const T* gamma, const T* mean,
                      const T* invstd, bool training, T* dx, T* dgamma, T* dbeta) {
    // g = dy * [y > 0] is the gradient at the BN output; xhat = (x - mean) * invstd.
    auto g = [&](int64_t i, int j) { return y[i * c + j] > T(0) ? double(dy[i * c + j]) : 0.0; };
    std::vector<double> sg(static_cast<size_t>(c)), sgx(static_cast<size_t>(c));
    chunked_column_sum(n, c, g, sg.data());
    chunked_column_sum(n, c, [&](int64_t i, int j) {
        return g(i, j) * (double(x[i * c + j]) - double(mean[j])) * double(invstd[j]);
    }, sgx.data());
    for (int j = 0; j < c; ++j) {
        dbeta[j] = T(sg[size_t(j)]);
        dgamma[j] = T(sgx[size_t(j)]);
    }
    const double inv_n = 1.0 / double(std::max<int64_t>(n, 1));
#pragma omp parallel for schedule(static) if (n > 4096)
    for (int64_t i = 0; i < n; ++i)
        for (int j = 0; j < c; ++j) {
            double s = double(gamma[j]) * double(invstd[j]);
            double xhat = (double(x[i * c + j]) - double(mean[j])) * double(invstd[j]);
            double gij = g(i, j);
            dx[i * c + j] = training ? T(s * (gij - inv_n * sg[size_t(j)] - xhat * inv_n * sgx[size_t(j)]))
                                     : T(s * gij);
        }
}

template <class T>
void scatter_to_dense(const T* f, const int32_t* coords, int64_t n, int c, int B, int D, int H, int W, T* dense) {
    const int64_t plane = int64_t(D) * H * W;
    std::memset(dense, 0, sizeof(T) * size_t(B) * size_t(c) * size_t(plane));
#pragma omp parallel for schedule(static) if (n > 4096)
    for (int64_t i = 0; i < n; ++i) {
        const int32_t* q = coords + 4 * i;
        T* base = dense + int64_t(q[0]) * c * plane + (int64_t(q[1]) * H + q[2]) * W + q[3];
        for (int j = 0; j < c; ++j) base[j * plane] = f[i * c + j];
    }
}

template <class T>
void gather_from_dense(const T* dense, const int32_t* coords, int64_t n, int c, int B, int D, int H, int W,
                       T* f) {
    const int64_t plane = int64_t(D) * H * W;
#pragma omp parallel for schedule(static) if (n > 4096)
    for (int64_t i = 0; i < n; ++i) {
        const int32_t* q = coords + 4 * i;
        const T* base = dense + int64_t(q[0]) * c * plane + (int64_t(q[1]) * H + q[2]) * W + q[3];
        for (int j = 0; j < c; ++j) f[i * c + j] = base[j * plane];
    }
}

#define LSF_INSTANTIATE(T)                                                                                 \
    template void column_sum<T>(const T*, int64_t, int, T*);                                              \
    template void bn_relu_forward<T>(const T*, int64_t, int, const T*, const T*, T*, T*, bool, double, double, \
                                     T*, T*, T*);                                                          \
    template void bn_relu_backward<T>(const T*, const T*, const T*, int64_t, int, const T*, const T*, const T*, \
                                      bool, T*, T*, T*);                                                   \
    template void scatter_to_dense<T>(const T*, const int32_t*, int64_t, int, int, int, int, int, T*);     \
    template void gather_from_dense<T>(const T*, const int32_t*, int64_t, int, int, int, int, int, T*);
LSF_INSTANTIATE(float)
LSF_INSTANTIATE(double)
#undef LSF_INSTANTIATE

}  // namespace lsf::sparse
