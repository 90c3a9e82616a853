// Independent double-precision oracles of one GERA frame (tests only): the reference code's
// explicit cost matrix (3DOD-LSF gromovWasserstein.L with l_type 'KL')
//   C = (A_S log(A_S + 1e-7) - A_S) p 1^T + 1 q^T A_T^T - A_S T log(A_T + 1e-7)^T,  G = sum C * T,
// and the defining quadruple sum G = sum_{ijkl} l(A_S(i,k), A_T(j,l)) T_ij T_kl (O(N^4)).
#pragma once
#include <cmath>
#include <vector>

namespace lsf::test {

using Mat = std::vector<double>;  // (n, n) row-major

// Cosine graph of f (n, d) row-major with max(|f_i| |f_j|, 1e-8).
inline Mat oracle_cosine(const double* f, int n, int d) {
    Mat a(size_t(n * n));
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            double dot = 0, ni = 0, nj = 0;
            for (int k = 0; k < d; ++k) {
                dot += f[i * d + k] * f[j * d + k];
                ni += f[i * d + k] * f[i * d + k];
                nj += f[j * d + k] * f[j * d + k];
            }
            a[size_t(i * n + j)] = dot / std::max(std::sqrt(ni) * std::sqrt(nj), 1e-8);
        }
    return a;
}

// The plan from boxes (n, 7): Delta = |dc| + |dsize| + |dheading| (optionally wrapped).
inline Mat oracle_plan(const float* b, int n, double lambda, double eps, bool normalize, bool wrap) {
    Mat t(size_t(n * n));
    double total = 0;
    for (int i = 0; i < n; ++i)
        for (int m = 0; m < n; ++m) {
            double dc = 0, ds = 0;
            for (int k = 0; k < 3; ++k) {
                dc += std::pow(double(b[i * 7 + k]) - b[m * 7 + k], 2);
                ds += std::pow(double(b[i * 7 + 3 + k]) - b[m * 7 + 3 + k], 2);
            }
            double dr = std::abs(double(b[i * 7 + 6]) - b[m * 7 + 6]);
            if (wrap) dr = std::min(std::fmod(dr, 2 * M_PI), 2 * M_PI - std::fmod(dr, 2 * M_PI));
            const double r = (i == m) + lambda / (std::sqrt(dc) + std::sqrt(ds) + dr + eps);
            t[size_t(i * n + m)] = r;
            total += r;
        }
    if (normalize)
        for (double& v : t) v /= total;
    return t;
}

inline Mat matmul_nn(const Mat& x, const Mat& y, int n, bool transpose_y = false) {
    Mat z(size_t(n * n), 0.0);
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < n; ++k)
            for (int j = 0; j < n; ++j)
                z[size_t(i * n + j)] += x[size_t(i * n + k)] * (transpose_y ? y[size_t(j * n + k)] : y[size_t(k * n + j)]);
    return z;
}

inline double oracle_explicit(const Mat& as, const Mat& at, const Mat& t, int n) {
    std::vector<double> p(size_t(n), 0.0), q(size_t(n), 0.0);
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            p[size_t(i)] += t[size_t(i * n + j)];
            q[size_t(j)] += t[size_t(i * n + j)];
        }
    Mat f1(size_t(n * n)), logt(size_t(n * n));
    for (int i = 0; i < n * n; ++i) {
        f1[size_t(i)] = as[size_t(i)] * std::log(as[size_t(i)] + 1e-7) - as[size_t(i)];
        logt[size_t(i)] = std::log(at[size_t(i)] + 1e-7);
    }
    const Mat ast = matmul_nn(as, t, n);
    const Mat c3 = matmul_nn(ast, logt, n, true);  // A_S T log(A_T)^T
    double g = 0;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            double c1 = 0, c2 = 0;
            for (int k = 0; k < n; ++k) c1 += f1[size_t(i * n + k)] * p[size_t(k)];   // (f1 p 1^T)_ij
            for (int l = 0; l < n; ++l) c2 += q[size_t(l)] * at[size_t(j * n + l)];   // (1 q^T A_T^T)_ij
            g += (c1 + c2 - c3[size_t(i * n + j)]) * t[size_t(i * n + j)];
        }
    return g;
}

inline double oracle_quadruple(const Mat& as, const Mat& at, const Mat& t, int n) {
    auto ell = [](double a, double b) { return a * std::log(a + 1e-7) - a + b - a * std::log(b + 1e-7); };
    double g = 0;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
            for (int k = 0; k < n; ++k)
                for (int l = 0; l < n; ++l)
                    g += ell(as[size_t(i * n + k)], at[size_t(j * n + l)]) * t[size_t(i * n + j)] * t[size_t(k * n + l)];
    return g;
}

}  // namespace lsf::test
