// Kernels over the feature matrix of a sparse tensor (rows = active voxels): BatchNorm1d + ReLU as
// in VoxelBackBone8x's post_act_block (eps 1e-3, momentum 0.01, docs/detectors.md), bias add and
// column sums, and densification (spconv SparseConvTensor.dense(), OpenPCDet HeightCompression).
// Reductions run over fixed 512-row chunks summed in chunk order, in double, so results do not
// depend on the thread count. Templated on float / double (gradient checks run in double).
#pragma once
#include <cstdint>

namespace lsf::sparse {

// Per-column sum of x (n, c) into out (c), deterministic.
template <class T> void column_sum(const T* x, int64_t n, int c, T* out);

// y (n, c) = relu(gamma * (x - mean) * invstd + beta). Training: batch statistics, written to
// mean/invstd (c) for backward, and running stats updated (unbiased variance, as PyTorch).
// Eval: running stats are used and copied into mean/invstd.
template <class T>
void bn_relu_forward(const T* x, int64_t n, int c, const T* gamma, const T* beta, T* running_mean,
                     T* running_var, bool training, double momentum, double eps, T* mean, T* invstd, T* y);
// Gradients given y (the forward output, for the ReLU mask) and dy. dgamma/dbeta overwritten.
template <class T>
void bn_relu_backward(const T* x, const T* y, const T* dy, int64_t n, int c, const T* gamma, const T* mean,
                      const T* invstd, bool training, T* dx, T* dgamma, T* dbeta);

// Densify features (n, c) at coords (n, 4) (b, z, y, x) into dense (B, c, D, H, W), zero elsewhere.
// (B, c, D, H, W) read as (B, c*D, H, W) is HeightCompression: BEV channel = ch*D + z.
template <class T>
void scatter_to_dense(const T* features, const int32_t* coords, int64_t n, int c, int B, int D, int H, int W,
                      T* dense);
// Its adjoint: features (n, c) = dense values at the coords.
template <class T>
void gather_from_dense(const T* dense, const int32_t* coords, int64_t n, int c, int B, int D, int H, int W,
                       T* features);

}  // namespace lsf::sparse
