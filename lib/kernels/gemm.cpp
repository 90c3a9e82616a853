// GEMM kernels (see gemm.h). The float fast path is oneDNN's sgemm as a fixed set of single-threaded
// tasks: tiles of C, and for K-heavy products slices of K summed in order, planned from (M, N, K)
// only, so each element's summation order is fixed by the shapes. One multi-threaded dnnl_sgemm
// call splits K across threads when M x N is small next to K (the ROI head's 128 x 128 x 12544
// shared FC, the anchor head's weight gradient), which made the bits depend on the thread count.
#include "lib/kernels/gemm.h"

#include <Eigen/Core>
#include <algorithm>
#include <memory>

#ifdef LSF_WITH_ONEDNN
#include <dnnl.h>
#endif
#ifdef _OPENMP
#include <omp.h>
#endif

#include "lib/core/allocator.h"
#include "lib/core/check.h"

namespace lsf::kernels {

template <class T>
void gemm_ref(bool ta, bool tb, int64_t M, int64_t N, int64_t K, T alpha, const T* A, int64_t lda, const T* B,
              int64_t ldb, T beta, T* C, int64_t ldc) {
    for (int64_t i = 0; i < M; ++i)
        for (int64_t j = 0; j < N; ++j) {
            T s = 0;
            for (int64_t k = 0; k < K; ++k) {
                T a = ta ? A[k * lda + i] : A[i * lda + k];
                T b = tb ? B[j * ldb + k] : B[k * ldb + j];
                s += a * b;
            }
            C[i * ldc + j] = alpha * s + (beta == T(0) ? T(0) : beta * C[i * ldc + j]);
        }
}

namespace {
template <class T>
using RowMat = Eigen::Map<const Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>, 0,
                          Eigen::OuterStride<>>;
template <class T>
using RowMatOut = Eigen::Map<Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>, 0,
                             Eigen::OuterStride<>>;

template <class T>
void gemm_eigen(bool ta, bool tb, int64_t M, int64_t N, int64_t K, T alpha, const T* A, int64_t lda, const T* B,
                int64_t ldb, T beta, T* C, int64_t ldc) {
    RowMatOut<T> c(C, M, N, Eigen::OuterStride<>(ldc));
    if (beta == T(0)) c.setZero();
    else if (beta != T(1)) c *= beta;
    RowMat<T> a(A, ta ? K : M, ta ? M : K, Eigen::OuterStride<>(lda));
    RowMat<T> b(B, tb ? N : K, tb ? K : N, Eigen::OuterStride<>(ldb));
    if (!ta && !tb) c.noalias() += alpha * a * b;
    else if (ta && !tb) c.noalias() += alpha * a.transpose() * b;
    else if (!ta && tb) c.noalias() += alpha * a * b.transpose();
    else c.noalias() += alpha * a.transpose() * b.transpose();
}

#ifdef LSF_WITH_ONEDNN
// How C = op(A) op(B) is cut into single-threaded sgemm tasks: a grid of rows x cols tiles of C
// and, for K-heavy products, k_chunks slices of K whose partial products are summed in slice
// order. A function of (M, N, K) only, never of the thread count.
struct SgemmPlan {
    int64_t rows, cols;        // tile size (the last tile of a row / column may be smaller)
    int64_t k_chunk, k_chunks; // K slice length and count (1: K whole, straight into C)
};

SgemmPlan sgemm_plan(int64_t M, int64_t N, int64_t K) {
    constexpr int64_t kMaxTasks = 16, kMinWork = int64_t(1) << 22, kMinSide = 64, kMinChunk = 2048;
    constexpr int64_t kMaxPartial = int64_t(1) << 21;  // floats of partial products (8 MB)
    SgemmPlan p{M, N, K, 1};
    const int64_t slices = std::min({kMaxTasks, K / kMinChunk, kMaxPartial / (M * N)});
    if (K >= 2 * std::max(M, N) && slices >= 2) {  // K-heavy: slicing K keeps every tile large
        p.k_chunk = (K + slices - 1) / slices;
        p.k_chunks = (K + p.k_chunk - 1) / p.k_chunk;
    }
    for (;;) {  // halve the longer tile side while tasks are few and the halves stay big enough
        const int64_t tasks = ((M + p.rows - 1) / p.rows) * ((N + p.cols - 1) / p.cols) * p.k_chunks;
        const bool split_rows = p.rows >= p.cols;
        const int64_t half = ((split_rows ? p.rows : p.cols) + 1) / 2, other = split_rows ? p.cols : p.rows;
        if (tasks >= kMaxTasks || half < kMinSide || half * other * p.k_chunk < kMinWork) return p;
        (split_rows ? p.rows : p.cols) = half;
    }
}

// C (m x n, at rows i0.., columns j0..) = alpha * op(A) op(B) over K indices [k0, k0 + kn) + beta * C,
// on the calling thread only: oneDNN sizes its own split by this thread's OpenMP thread count (set
// to 1 meanwhile), and a split of K across threads is what made the bits depend on that count.
int sgemm_task(bool ta, bool tb, int64_t i0, int64_t m, int64_t j0, int64_t n, int64_t k0, int64_t kn, float alpha,
               const float* A, int64_t lda, const float* B, int64_t ldb, float beta, float* C, int64_t ldc) {
#ifdef _OPENMP
    struct OneThread {
        int prev = omp_get_max_threads();
        OneThread() { omp_set_num_threads(1); }
        ~OneThread() { omp_set_num_threads(prev); }
    } one_thread;
#endif
    const float* a = ta ? A + k0 * lda + i0 : A + i0 * lda + k0;  // A is (K, M) when transposed
    const float* b = tb ? B + j0 * ldb + k0 : B + k0 * ldb + j0;  // B is (N, K) when transposed
    return int(dnnl_sgemm(ta ? 'T' : 'N', tb ? 'T' : 'N', m, n, kn, alpha, a, lda, b, ldb, beta, C, ldc));
}

bool in_parallel_region() {
#ifdef _OPENMP
    return omp_in_parallel() != 0;
#else
    return false;
#endif
}

// Every task of the plan, on this thread's team (on this thread alone when called from inside a
// parallel region); the K slices land in `partial` (k_chunks x M x N) and are summed in order.
void sgemm_planned(bool ta, bool tb, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
                   const float* B, int64_t ldb, float beta, float* C, int64_t ldc) {
    const SgemmPlan p = sgemm_plan(M, N, K);
    const int64_t tr = (M + p.rows - 1) / p.rows, tc = (N + p.cols - 1) / p.cols, tiles = tr * tc;
    const bool sliced = p.k_chunks > 1;
    std::shared_ptr<uint8_t> buf;  // (k_chunks, M, N) partial products
    if (sliced) buf = allocate_storage(sizeof(float) * size_t(p.k_chunks * M * N));
    float* partial = reinterpret_cast<float*>(buf.get());
    int status = int(dnnl_success);  // no exception may leave a parallel loop
    const bool spread = tiles * p.k_chunks > 1 && !in_parallel_region();
#pragma omp parallel for schedule(static) if (spread)
    for (int64_t q = 0; q < tiles * p.k_chunks; ++q) {
        const int64_t c = q / tiles, i0 = (q % tiles) / tc * p.rows, j0 = (q % tc) * p.cols;
        const int64_t m = std::min(p.rows, M - i0), n = std::min(p.cols, N - j0), k0 = c * p.k_chunk;
        const int64_t kn = std::min(p.k_chunk, K - k0);
        float* out = sliced ? partial + c * M * N + i0 * N + j0 : C + i0 * ldc + j0;
        const int st = sgemm_task(ta, tb, i0, m, j0, n, k0, kn, sliced ? 1.f : alpha, A, lda, B, ldb,
                                  sliced ? 0.f : beta, out, sliced ? N : ldc);
        if (st != int(dnnl_success)) {
#pragma omp atomic write
            status = st;
        }
    }
    LSF_CHECK(status == int(dnnl_success), "dnnl_sgemm failed with status %d (M=%lld N=%lld K=%lld)", status,
              (long long)M, (long long)N, (long long)K);
    if (!sliced) return;
#pragma omp parallel for schedule(static) if (spread && M * N > 16384)
    for (int64_t i = 0; i < M; ++i)
        for (int64_t j = 0; j < N; ++j) {
            float s = partial[size_t(i * N + j)];
            for (int64_t c = 1; c < p.k_chunks; ++c) s += partial[size_t((c * M + i) * N + j)];
            float& y = C[i * ldc + j];
            y = alpha * s + (beta == 0.f ? 0.f : beta * y);  // beta 0: C is not read (BLAS)
        }
}
#endif
}  // namespace

template <>
void gemm<float>(bool ta, bool tb, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
                 const float* B, int64_t ldb, float beta, float* C, int64_t ldc) {
    if (M == 0 || N == 0) return;
#ifdef LSF_WITH_ONEDNN
    if (K > 0) return sgemm_planned(ta, tb, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc);
#endif
    gemm_eigen<float>(ta, tb, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc);
}

template <>
void gemm<double>(bool ta, bool tb, int64_t M, int64_t N, int64_t K, double alpha, const double* A, int64_t lda,
                  const double* B, int64_t ldb, double beta, double* C, int64_t ldc) {
    if (M == 0 || N == 0) return;
    gemm_eigen<double>(ta, tb, M, N, K, alpha, A, lda, B, ldb, beta, C, ldc);
}

template void gemm_ref<float>(bool, bool, int64_t, int64_t, int64_t, float, const float*, int64_t, const float*,
                              int64_t, float, float*, int64_t);
template void gemm_ref<double>(bool, bool, int64_t, int64_t, int64_t, double, const double*, int64_t,
                               const double*, int64_t, double, double*, int64_t);

}  // namespace lsf::kernels
