// matmul (2-D and batched 3-D), linear (PyTorch layout: W is (out, in)) and a 2-D transpose.
// Backward of C = A B: dA = dC B^T, dB = A^T dC — the same GEMM kernel with transpose flags.
#include "lib/kernels/gemm.h"
#include "lib/ops/dispatch.h"
#include "lib/ops/ops.h"

namespace lsf {
namespace {

// out (B, M, N) = op(a) (B, M, K) x op(b) (B, K, N), with 2-D inputs as B = 1. No autograd.
Tensor matmul_raw(const Tensor& a, bool ta, const Tensor& b, bool tb) {
    const bool batched = a.dim() == 3;
    const int64_t B = batched ? a.size(0) : 1;
    const int64_t ar = a.size(-2), ac = a.size(-1), br = b.size(-2), bc = b.size(-1);
    const int64_t M = ta ? ac : ar, K = ta ? ar : ac, N = tb ? br : bc;
    LSF_CHECK((tb ? bc : br) == K, "matmul: inner sizes differ: %s x %s", a.str().c_str(), b.str().c_str());
    Tensor out = Tensor::empty(batched ? Shape{B, M, N} : Shape{M, N}, a.dtype());
    LSF_DISPATCH_FLOAT(a.dtype(), T, {
        for (int64_t i = 0; i < B; ++i)
            kernels::gemm<T>(ta, tb, M, N, K, T(1), a.data<T>() + i * ar * ac, ac, b.data<T>() + i * br * bc, bc,
                             T(0), out.data<T>() + i * M * N, N);
    });
    return out;
}

}  // namespace

Tensor matmul(const Tensor& a, const Tensor& b) {
    check_float_pair(a, b, "matmul");
    LSF_CHECK((a.dim() == 2 && b.dim() == 2) || (a.dim() == 3 && b.dim() == 3 && a.size(0) == b.size(0)),
              "matmul: expected (M, K) x (K, N) or (B, M, K) x (B, K, N), got %s x %s", a.str().c_str(),
              b.str().c_str());
    Tensor out = matmul_raw(a, false, b, false);
    if (needs_grad(a, b))
        record(out, Op::matmul, {a, b}, [a = a.detach(), b = b.detach()](const Tensor& g) -> Grads {
            return {matmul_raw(g, false, b, true), matmul_raw(a, true, g, false)};
        });
    return out;
}

Tensor transpose2d(const Tensor& x) {
    LSF_CHECK(x.dim() == 2, "transpose2d: expected a 2-D tensor, got %s", x.str().c_str());
    return permute(x, {1, 0});
}

Tensor linear(const Tensor& x, const Tensor& w, const Tensor& bias) {
    check_float_pair(x, w, "linear");
    LSF_CHECK(x.dim() == 2 && w.dim() == 2 && x.size(1) == w.size(1),
              "linear: expected x (N, I) and weight (O, I), got %s and %s", x.str().c_str(), w.str().c_str());
    Tensor y = matmul_raw(x, false, w, true);  // (N, O)
    if (bias.defined()) {
        check_shape(bias, {w.size(0)}, "linear bias");
        NoGradGuard ng;
        add_(y, bias);
    }
    if (needs_grad(x, w, bias))
        record(y, Op::linear, {x, w, bias}, [x = x.detach(), w = w.detach(), has_b = bias.defined()](const Tensor& g) -> Grads {
            Tensor gb = has_b ? sum(g, {0}) : Tensor();
            return {matmul_raw(g, false, w, false), matmul_raw(g, true, x, false), gb};
        });
    return y;
}

}  // namespace lsf
