// Row-major GEMM: C = alpha * op(A) * op(B) + beta * C, op = transpose when ta/tb is set.
// A is (M, K) after op, B is (K, N) after op; lda/ldb/ldc are row strides in elements.
// gemm_ref is the plain triple loop kept as the oracle; gemm is the fast path (oneDNN sgemm for
// float when built with oneDNN, else Eigen), tested against gemm_ref. Its bits do not depend on
// the thread count or on where the operands sit in memory (tests/core/test_determinism_gemm.cpp).
#pragma once
#include <cstdint>

namespace lsf::kernels {

template <class T>
void gemm_ref(bool ta, bool tb, int64_t M, int64_t N, int64_t K, T alpha, const T* A, int64_t lda, const T* B,
              int64_t ldb, T beta, T* C, int64_t ldc);

template <class T>
void gemm(bool ta, bool tb, int64_t M, int64_t N, int64_t K, T alpha, const T* A, int64_t lda, const T* B,
          int64_t ldb, T beta, T* C, int64_t ldc);

}  // namespace lsf::kernels
