// The primitive ops: every function here records its backward when needed (lib/autograd) and has
// a plain reference kernel (lib/kernels/) and a float64 gradient check (tests/core/).
// Every recorded op is a line of lib/ops/ops.def (record() takes its Op); test_op_table fails when a
// listed op has no gradient check in any test binary.
// Conventions: f32 or f64 inputs (same dtype), index tensors i64 (or i32 where noted), shapes
// written as (B, C, H, W) etc. Broadcasting follows NumPy rules.
#pragma once
#include <vector>

#include "lib/autograd/autograd.h"
#include "lib/core/tensor.h"

namespace lsf {

// ---- elementwise, broadcasting (ops_elementwise.cpp) ----
Tensor add(const Tensor& a, const Tensor& b);
Tensor sub(const Tensor& a, const Tensor& b);
Tensor mul(const Tensor& a, const Tensor& b);
Tensor div(const Tensor& a, const Tensor& b);
Tensor add_scalar(const Tensor& a, double s);
Tensor mul_scalar(const Tensor& a, double s);
inline Tensor operator+(const Tensor& a, const Tensor& b) { return add(a, b); }
inline Tensor operator-(const Tensor& a, const Tensor& b) { return sub(a, b); }
inline Tensor operator*(const Tensor& a, const Tensor& b) { return mul(a, b); }
inline Tensor operator/(const Tensor& a, const Tensor& b) { return div(a, b); }
inline Tensor operator*(const Tensor& a, double s) { return mul_scalar(a, s); }
inline Tensor operator*(double s, const Tensor& a) { return mul_scalar(a, s); }
inline Tensor operator+(const Tensor& a, double s) { return add_scalar(a, s); }
inline Tensor operator-(const Tensor& a, double s) { return add_scalar(a, -s); }
// In place, no history (optimizers, gradient accumulation): a += b with b broadcast to a.
void add_(Tensor& a, const Tensor& b);
void mul_scalar_(Tensor& a, double s);

// ---- unary (ops_unary.cpp) ----
Tensor neg(const Tensor& x);
Tensor relu(const Tensor& x);
Tensor sigmoid(const Tensor& x);
Tensor softplus(const Tensor& x);  // log(1 + exp(x)), stable
Tensor exp(const Tensor& x);
Tensor log(const Tensor& x);
Tensor sqrt(const Tensor& x);
Tensor abs(const Tensor& x);
Tensor clamp(const Tensor& x, double lo, double hi);  // gradient 0 outside [lo, hi]
Tensor sin(const Tensor& x);
Tensor cos(const Tensor& x);

// ---- reductions (ops_reduce.cpp; max/argmax: ops_reduce_max.cpp); axes may be negative; keepdim keeps
// size-1 axes ----
Tensor sum(const Tensor& x);  // all elements -> shape ()
Tensor sum(const Tensor& x, const std::vector<int64_t>& axes, bool keepdim = false);
Tensor mean(const Tensor& x);
Tensor mean(const Tensor& x, const std::vector<int64_t>& axes, bool keepdim = false);
Tensor max(const Tensor& x, int64_t axis, bool keepdim = false);  // gradient to the first argmax
Tensor argmax(const Tensor& x, int64_t axis);                      // i64, no gradient
// Sum `x` down to `shape` (the adjoint of broadcasting `shape` up to x's shape).
Tensor sum_to(const Tensor& x, const Shape& shape);

// ---- linear algebra (ops_matmul.cpp) ----
Tensor matmul(const Tensor& a, const Tensor& b);  // (M, K) x (K, N) or batched (B, M, K) x (B, K, N)
Tensor linear(const Tensor& x, const Tensor& weight, const Tensor& bias);  // x (N, I), W (O, I), b (O) or undefined
Tensor transpose2d(const Tensor& x);  // (M, N) -> (N, M)

// ---- shape and indexing (reshape, permute: ops_view.cpp; the rest: ops_shape.cpp) ----
Tensor reshape(const Tensor& x, const Shape& shape);  // one -1 allowed; shares storage
Tensor permute(const Tensor& x, const std::vector<int64_t>& perm);
Tensor concat(const std::vector<Tensor>& xs, int64_t axis);
Tensor slice(const Tensor& x, int64_t axis, int64_t start, int64_t end);  // [start, end)
Tensor index_select(const Tensor& x, int64_t axis, const Tensor& index);  // index i64 (K)
// out = zeros(shape with out.size(axis) = dim_size); out[index[i]] += src[i] along axis.
Tensor scatter_add(const Tensor& src, int64_t axis, const Tensor& index, int64_t dim_size);
// out[..., i, ...] = x[..., index[..., i, ...], ...] (torch.gather): index i64 with x's rank.
Tensor gather(const Tensor& x, int64_t axis, const Tensor& index);

// ---- neural-network primitives (ops_nn.cpp, ops_conv.cpp, ops_norm.cpp) ----
// conv2d: x (B, Ci, H, W), w (Co, Ci, kh, kw), b (Co) or undefined. oneDNN when available.
Tensor conv2d(const Tensor& x, const Tensor& w, const Tensor& b, int stride = 1, int padding = 0);
// Transposed conv2d (PyTorch ConvTranspose2d): w (Ci, Co, kh, kw), out = (H-1)*s - 2p + k.
Tensor conv_transpose2d(const Tensor& x, const Tensor& w, const Tensor& b, int stride = 1, int padding = 0);
// Batch norm over (N, C) or (N, C, L) [1d] and (B, C, H, W) [2d]. In training mode uses batch
// statistics and updates running_mean/var in place (momentum as PyTorch: new = (1-m) old + m batch,
// unbiased var for the running estimate); in eval uses the running statistics.
Tensor batch_norm(const Tensor& x, const Tensor& gamma, const Tensor& beta, Tensor& running_mean,
                  Tensor& running_var, bool training, double momentum = 0.01, double eps = 1e-3);
// relu(batch_norm(...)) in one pass (OpenPCDet's BN + ReLU pairs); same arguments and statistics.
Tensor batch_norm_relu(const Tensor& x, const Tensor& gamma, const Tensor& beta, Tensor& running_mean,
                       Tensor& running_var, bool training, double momentum = 0.01, double eps = 1e-3);
Tensor dropout(const Tensor& x, double p, bool training, uint64_t seed);
Tensor softmax(const Tensor& x, int64_t axis);
Tensor log_softmax(const Tensor& x, int64_t axis);

// ---- sampling (ops_sample.cpp) ----
// Bilinear sampling at pixel positions (torch grid_sample: bilinear, zeros padding, pixel units):
// x (B, C, H, W); row n samples the P = px.size() / frame.size() points [n P, (n+1) P) of frame
// frame[n] at (px, py) (x along W, y along H) -> (N, C, P). Taps outside the map count 0.
// Gradient to x only (the positions are constants).
Tensor bilinear_sample(const Tensor& x, const std::vector<int64_t>& frame, const std::vector<double>& px,
                       const std::vector<double>& py);

// ---- losses (ops_loss.cpp; elementwise unless noted; reduce with sum/mean) ----
Tensor smooth_l1(const Tensor& pred, const Tensor& target, double beta);  // OpenPCDet WeightedSmoothL1Loss core
// Sigmoid focal loss per element (OpenPCDet SigmoidFocalClassificationLoss): logits and 0/1 targets.
Tensor sigmoid_focal_loss(const Tensor& logits, const Tensor& targets, double alpha = 0.25, double gamma = 2.0);
// Cross-entropy with logits: logits (N, K), target class i64 (N) -> per-row loss (N).
Tensor cross_entropy(const Tensor& logits, const Tensor& target);
// Binary cross-entropy with logits, elementwise (targets in [0, 1]).
Tensor binary_cross_entropy_with_logits(const Tensor& logits, const Tensor& targets);

}  // namespace lsf
