// The dense layers OpenPCDet's 2-D parts are built from (torch.nn spellings and state_dict names):
// Linear, Conv2d, ConvTranspose2d, BatchNorm1d/2d, ReLU, ZeroPad2d, Dropout. Every constructor
// takes the Rng that initialises it (PyTorch defaults, nn/init.h) so a model is reproducible.
// BatchNorm defaults are OpenPCDet's (eps 1e-3, momentum 0.01), not PyTorch's (1e-5, 0.1).
// Shapes: B batch, N rows, C channels, H/W grid rows/cols. Each forward checks its input shape.
#pragma once
#include <cstdint>
#include <vector>

#include "lib/core/rng.h"
#include "nn/module.h"

namespace lsf::nn {

// y = x W^T + b.  x (N, in) or (..., in) -> (..., out).  weight (out, in), bias (out).
class Linear : public Layer {
public:
    Linear(int64_t in_features, int64_t out_features, bool bias, Rng& rng, DType dtype = DType::f32);
    Tensor forward(const Tensor& x) override;
    void reset_parameters(Rng& rng);
    int64_t in_features, out_features;
    Tensor weight, bias;  // bias undefined when bias = false
};

// x (B, C_in, H, W) -> (B, C_out, H', W'), H' = (H + 2p - k) / s + 1.  weight (C_out, C_in, k, k).
class Conv2d : public Layer {
public:
    Conv2d(int64_t in_channels, int64_t out_channels, int kernel_size, int stride, int padding, bool bias, Rng& rng,
           DType dtype = DType::f32);
    Tensor forward(const Tensor& x) override;
    void reset_parameters(Rng& rng);
    int64_t in_channels, out_channels;
    int kernel_size, stride, padding;
    Tensor weight, bias;
};

// x (B, C_in, H, W) -> (B, C_out, (H-1)s - 2p + k, ...).  weight (C_in, C_out, k, k) as in PyTorch.
class ConvTranspose2d : public Layer {
public:
    ConvTranspose2d(int64_t in_channels, int64_t out_channels, int kernel_size, int stride, int padding, bool bias,
                    Rng& rng, DType dtype = DType::f32);
    Tensor forward(const Tensor& x) override;
    void reset_parameters(Rng& rng);
    int64_t in_channels, out_channels;
    int kernel_size, stride, padding;
    Tensor weight, bias;
};

// Batch normalisation with learnable weight/bias (C) and buffers running_mean (C),
// running_var (C), num_batches_tracked (i64 scalar). Training: batch statistics, running stats
// updated in place (new = (1 - momentum) old + momentum batch); eval: running statistics.
class BatchNorm : public Layer {
public:
    Tensor forward(const Tensor& x) override;
    Tensor forward_relu(const Tensor& x);  // relu(forward(x)) in one batch_norm_relu pass, same side effects
    // The side effects of one training-mode batch, in one place for every path that runs this
    // module: num_batches_tracked += 1, and, given the batch statistics a fused kernel computed
    // (mean and biased variance (C) over `count` values per channel), the running estimates moved by
    // momentum (kernels::bn_update_running, the batch_norm op's rule; the op moves them itself).
    // Nothing in eval mode.
    void track_batch();
    void track_batch(const std::vector<double>& mean, const std::vector<double>& var, int64_t count);
    void reset_parameters();  // weight 1, bias 0, mean 0, var 1, count 0
    int64_t num_features;
    double eps, momentum;
    Tensor weight, bias, running_mean, running_var, num_batches_tracked;

protected:
    BatchNorm(const char* type, int64_t num_features, double eps, double momentum, DType dtype);
    virtual void check_input(const Tensor& x) const = 0;
};

class BatchNorm1d : public BatchNorm {  // x (N, C) or (N, C, L)
public:
    explicit BatchNorm1d(int64_t num_features, double eps = 1e-3, double momentum = 0.01, DType dtype = DType::f32)
        : BatchNorm("BatchNorm1d", num_features, eps, momentum, dtype) {}

private:
    void check_input(const Tensor& x) const override;
};

class BatchNorm2d : public BatchNorm {  // x (B, C, H, W)
public:
    explicit BatchNorm2d(int64_t num_features, double eps = 1e-3, double momentum = 0.01, DType dtype = DType::f32)
        : BatchNorm("BatchNorm2d", num_features, eps, momentum, dtype) {}

private:
    void check_input(const Tensor& x) const override;
};

class ReLU : public Layer {
public:
    ReLU() : Layer("ReLU") {}
    Tensor forward(const Tensor& x) override;
};

// Zero padding of the last two axes by `padding` on every side: (B, C, H, W) -> (B, C, H+2p, W+2p).
// OpenPCDet's BaseBEVBackbone starts each block with ZeroPad2d(1) + Conv2d(padding = 0).
class ZeroPad2d : public Layer {
public:
    explicit ZeroPad2d(int padding) : Layer("ZeroPad2d"), padding(padding) {}
    Tensor forward(const Tensor& x) override;
    int padding;
};

// Inverted dropout; active only in training mode. Each forward draws its mask seed from `rng`
// (owned, seeded at construction; save rng.state() with a checkpoint for exact resumption).
class Dropout : public Layer {
public:
    Dropout(double p, uint64_t seed) : Layer("Dropout"), p(p), rng(seed) {}
    Tensor forward(const Tensor& x) override;
    double p;
    Rng rng;
};

}  // namespace lsf::nn
