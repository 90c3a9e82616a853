// Runs an nn::Sequential the way OpenPCDet's blocks compute, with two exact fusions that keep the
// PyTorch module layout (and so the state_dict names) untouched: ZeroPad2d(p) + Conv2d(padding 0)
// becomes one conv2d with padding p, and BatchNorm + ReLU becomes one batch_norm_relu pass
// (running statistics and num_batches_tracked updated as BatchNorm::forward does).
#pragma once
#include "lib/core/tensor.h"
#include "nn/module.h"

namespace lsf::det {

Tensor forward_fused(nn::Sequential& seq, Tensor x);

}  // namespace lsf::det
