// Runs an nn::Sequential the way OpenPCDet's blocks compute, with two exact fusions that keep the
// PyTorch module layout (and so the state_dict names) untouched: ZeroPad2d(p) + Conv2d(padding 0)
// becomes one conv2d with padding p, and BatchNorm + ReLU becomes one batch_norm_relu pass
// (running statistics and num_batches_tracked updated as BatchNorm::forward does).
// conv_bn_groups reads the same pattern for the fused BEV paths.
#pragma once
#include <vector>

#include "lib/core/tensor.h"
#include "nn/layers.h"
#include "nn/module.h"

namespace lsf::det {

Tensor forward_fused(nn::Sequential& seq, Tensor x);

// One [ZeroPad2d] (Conv2d | ConvTranspose2d) BatchNorm [ReLU] group of a Sequential, the unit the
// fused BEV paths (backbones_2d/bev_fused_*) turn into one convolution.
struct ConvBnGroup {
    nn::Conv2d* conv = nullptr;             // exactly one of conv / deconv is set
    nn::ConvTranspose2d* deconv = nullptr;
    nn::BatchNorm* bn = nullptr;
    bool relu = false;
    int pad = 0;  // the ZeroPad2d padding before the conv (not counting the conv's own)
};
// seq as such groups, in order; false when a layer falls outside them or padding ends the sequence.
bool conv_bn_groups(nn::Sequential& seq, std::vector<ConvBnGroup>* out);

}  // namespace lsf::det
