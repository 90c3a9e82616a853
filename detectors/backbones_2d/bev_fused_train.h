// The training path of BaseBEVBackbone's blocks: a block [ZeroPad2d(p)] Conv2d (no bias) BatchNorm2d
// ReLU (Conv2d BatchNorm2d ReLU)* run as one autograd op whose activations stay in oneDNN's blocked
// layout from layer to layer, forward and backward (lib/kernels/conv_bn_relu_train_onednn.h), instead
// of each conv reordering NCHW <-> blocked around itself. Batch statistics, running-statistics update
// (momentum, unbiased variance) and num_batches_tracked are those of BatchNorm::forward; the result
// and every gradient agree with the layer-by-layer ops up to f32 rounding
// (tests/detectors/test_fused_bev.cpp).
#pragma once
#include "lib/core/tensor.h"
#include "nn/module.h"

namespace lsf::det {

// *y = seq(x) for x (B, C, H, W) f32 with every BN in training mode, recording one backward node
// ("conv_bn_relu_chain") when autograd needs it; false (nothing run, nothing updated) when seq is
// not of that form, oneDNN is not built in or has no primitive for a layer.
bool block_forward_fused_train(nn::Sequential& seq, const Tensor& x, Tensor* y);

}  // namespace lsf::det
