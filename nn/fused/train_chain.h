// The training chain of FusedSequential: a block [ZeroPad2d(p)] Conv2d (no bias) BatchNorm2d ReLU
// (Conv2d BatchNorm2d ReLU)* run as one autograd op ("conv_bn_relu_chain") whose activations stay in
// oneDNN's blocked layout from layer to layer, forward and backward
// (lib/kernels/conv_bn_relu_train_onednn.h), instead of each conv reordering NCHW <-> blocked around
// itself. Batch statistics come from the kernel; the running statistics and num_batches_tracked move
// through BatchNorm::track_batch, as in the layer-by-layer path. The result and every gradient agree
// with the layer-by-layer ops up to f32 rounding (tests/nn/test_fused.cpp). Precision::bf16 runs the
// kernel's bf16 mixed-precision chain (bf16 conv inputs, weights and conv gradients, f32 accumulation,
// BN + ReLU, weights and all gradients f32; tests/nn/test_fused_bf16.cpp).
#pragma once
#include <string>
#include <vector>

#include "lib/core/tensor.h"
#include "nn/fused/fused_sequential.h"
#include "nn/precision.h"

namespace lsf::nn {

// *y = the groups applied to x (B, C, H, W) with every BN in training mode, recording one backward
// node when autograd needs it. Returns "" when it ran, else why it could not (nothing run, nothing
// updated): no oneDNN, dtype, a conv bias, a missing ReLU, a BN in eval mode, output channels that
// do not fill 16-float blocks, or no oneDNN primitive for the shapes. With bf16, when oneDNN has no
// native bf16 primitive for the shapes the f32 chain runs instead and *bf16_fallback (when given)
// says why; it is left empty when the bf16 chain ran. The caller checks the CPU (require_avx512_bf16).
std::string forward_train_chain(const std::vector<ConvBnGroup>& groups, const Tensor& x, Tensor* y,
                                Precision precision = Precision::f32, std::string* bf16_fallback = nullptr);

}  // namespace lsf::nn
