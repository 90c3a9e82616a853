// Determinism of the float GEMM (lib/kernels/gemm.cpp): the same product gives the same bits for
// any OpenMP thread count and wherever its operands sit in memory. One multi-threaded dnnl_sgemm
// call split K across threads for K-heavy shapes (the ROI head's shared FC, 128 x 128 x 12544, and
// the anchor head's weight gradient), so `lsf train --threads 1` and `--threads 2` drifted apart in
// rcnn_loss_iou. Also from inside a parallel region, and the tiled / K-sliced plan against gemm_ref
// (alpha, beta, all transposes, ragged tiles; beta = 0 must not read C).
#include <omp.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "lib/kernels/gemm.h"
#include "tests/test_util.h"

using namespace lsf;

namespace {

struct GemmCase {
    bool ta, tb;
    int64_t M, N, K;
};

std::vector<float> uniform_values(size_t n, uint32_t seed) {  // exact in f32, in [-1, 1)
    std::vector<float> v(n);
    for (float& x : v) {
        seed = seed * 1664525u + 1013904223u;
        x = float(int32_t(seed >> 9) - (1 << 22)) / float(1 << 22);
    }
    return v;
}

// C = op(A) op(B) with `threads` OpenMP threads, operands copied `shift` floats past a 64-byte
// boundary (so every pointer has a different alignment), returned without the shift.
std::vector<float> run_gemm(const GemmCase& g, const std::vector<float>& a, const std::vector<float>& b, int threads,
                            int shift) {
    const int64_t lda = g.ta ? g.M : g.K, ldb = g.tb ? g.K : g.N;
    Tensor ta = Tensor::empty({int64_t(a.size()) + 16}), tb = Tensor::empty({int64_t(b.size()) + 16});
    Tensor tc = Tensor::zeros({g.M * g.N + 16});
    float *pa = ta.data<float>() + shift, *pb = tb.data<float>() + shift, *pc = tc.data<float>() + shift;
    std::memcpy(pa, a.data(), a.size() * sizeof(float));
    std::memcpy(pb, b.data(), b.size() * sizeof(float));
    const int prev = omp_get_max_threads();
    omp_set_num_threads(threads);
    kernels::gemm<float>(g.ta, g.tb, g.M, g.N, g.K, 1.f, pa, lda, pb, ldb, 0.f, pc, g.N);
    omp_set_num_threads(prev);
    return std::vector<float>(pc, pc + g.M * g.N);
}

bool same_bits(const std::vector<float>& x, const std::vector<float>& y) {
    return x.size() == y.size() && std::memcmp(x.data(), y.data(), x.size() * sizeof(float)) == 0;
}

}  // namespace

// Before the fix the first case (dnnl_sgemm's own K split on 2 threads) differed in the last bits.
TEST(GemmDeterminism, SameBitsForAnyThreadCountAndAlignment) {
    const GemmCase cases[] = {
        {false, true, 128, 128, 12544},  // SECONDHead shared_fc_layer.0 forward (sim/second_iou.yaml)
        {false, true, 20, 512, 8800},    // anchor-head weight gradient dW = dY X^T (O, C, HW)
        {true, false, 128, 3136, 128},   // a linear layer's weight gradient: 8 tiles of C
        {false, false, 96, 700, 64},     // small: a single task
        {false, true, 2, 3, 20000},      // tiny M x N, long K
    };
    for (const GemmCase& g : cases) {
        SCOPED_TRACE(testing::Message() << "ta " << g.ta << " tb " << g.tb << " M " << g.M << " N " << g.N << " K "
                                        << g.K);
        const std::vector<float> a = uniform_values(size_t(g.M * g.K), 1), b = uniform_values(size_t(g.K * g.N), 2);
        const std::vector<float> one = run_gemm(g, a, b, 1, 0);
        EXPECT_TRUE(same_bits(one, run_gemm(g, a, b, 2, 0))) << "1 vs 2 threads";
        EXPECT_TRUE(same_bits(one, run_gemm(g, a, b, 3, 0))) << "1 vs 3 threads";
        for (int shift : {1, 3, 4, 7})
            EXPECT_TRUE(same_bits(one, run_gemm(g, a, b, 2, shift))) << "operands shifted by " << shift << " floats";
        std::vector<float> inner[2];  // called from inside a parallel region (conv2d_1x1_nhwc does)
#pragma omp parallel num_threads(2)
        inner[omp_get_thread_num()] = run_gemm(g, a, b, omp_get_max_threads(), 0);
        EXPECT_TRUE(same_bits(one, inner[0]) && same_bits(one, inner[1])) << "inside a parallel region";
    }
}

// The tiled and K-sliced plans compute the BLAS contract: C = alpha op(A) op(B) + beta C, strided C,
// ragged last tiles, and beta = 0 leaves a NaN-filled C unread.
TEST(GemmDeterminism, PlannedGemmMatchesReference) {
    const GemmCase cases[] = {
        {false, false, 37, 45, 9000}, {true, false, 37, 45, 9000}, {false, true, 37, 45, 9000},  // K sliced
        {true, true, 37, 45, 9000},   {false, false, 301, 203, 300}, {true, true, 301, 203, 300},  // ragged tiles
        {false, true, 151, 130, 9000},  // K sliced and ragged tiles
    };
    for (const GemmCase& g : cases)
        for (float beta : {0.f, 0.5f}) {
            SCOPED_TRACE(testing::Message() << "ta " << g.ta << " tb " << g.tb << " M " << g.M << " K " << g.K
                                            << " beta " << beta);
            const int64_t lda = g.ta ? g.M : g.K, ldb = g.tb ? g.K : g.N, ldc = g.N + 3;
            const std::vector<float> a = uniform_values(size_t(g.M * g.K), 3), b = uniform_values(size_t(g.K * g.N), 4);
            std::vector<float> c_ref = uniform_values(size_t(g.M * ldc), 5);
            if (beta == 0.f) std::fill(c_ref.begin(), c_ref.end(), std::numeric_limits<float>::quiet_NaN());
            std::vector<float> c = c_ref;
            kernels::gemm_ref<float>(g.ta, g.tb, g.M, g.N, g.K, 1.5f, a.data(), lda, b.data(), ldb, beta, c_ref.data(),
                                     ldc);
            kernels::gemm<float>(g.ta, g.tb, g.M, g.N, g.K, 1.5f, a.data(), lda, b.data(), ldb, beta, c.data(), ldc);
            double worst = 0;
            for (int64_t i = 0; i < g.M; ++i)
                for (int64_t j = 0; j < g.N; ++j) {
                    const double e = std::fabs(double(c[size_t(i * ldc + j)]) - double(c_ref[size_t(i * ldc + j)]));
                    worst = std::isnan(e) ? INFINITY : std::max(worst, e);
                }
            // |entries| <= 1: a K-term f32 dot product is off by well under 1e-6 * K.
            EXPECT_LT(worst, 2e-6 * double(g.K)) << "largest difference to gemm_ref";
            for (int64_t i = 0; i < g.M; ++i)  // the padding columns of C are untouched
                for (int64_t j = g.N; j < ldc; ++j)
                    EXPECT_TRUE(beta == 0.f ? std::isnan(c[size_t(i * ldc + j)])
                                            : c[size_t(i * ldc + j)] == c_ref[size_t(i * ldc + j)]);
        }
}
