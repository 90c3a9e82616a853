// The block + deblock pyramid of OpenPCDet's BaseBEVBackbone over nn modules: level i runs
// blocks[i] on the previous level's block output (level 0: x) and deblocks[i] on its own block
// output; the deblock outputs are concatenated on channels. In eval mode with no gradient to record,
// each [ZeroPad2d] Conv2d / ConvTranspose2d + BatchNorm + [ReLU] group is folded into one convolution
// (w' = w * gamma / sqrt(var + eps) per output channel, b' = beta + (b - mean) * gamma / sqrt(var + eps))
// and the whole pyramid runs as one oneDNN chain with blocked activations
// (lib/kernels/conv2d_chain_onednn.h): the same function as the modules up to f32 rounding
// (tests/nn/test_fused.cpp), no gradient recorded. Otherwise each level is FusedSequential::forward.
#pragma once
#include <string>
#include <vector>

#include "lib/core/tensor.h"
#include "nn/fused/fused_sequential.h"
#include "nn/precision.h"

namespace lsf::nn {

struct PyramidOutput {
    Tensor out;                         // (B, sum of the deblocks' channels, Ho, Wo)
    std::vector<Tensor> block_outputs;  // per level (B, C_i, H_i, W_i)
};

// x (B, C, H, W). fused_inference = false: never the eval chain. `label` names the pyramid in
// messages ("BaseBEVBackbone"); a fallback from the eval chain is reported and counted
// (fused_sequential.h) like the training chain's. precision = bf16: the eval chain runs in bf16
// (conv2d_chain_onednn.h; outputs f32); it has no layer-by-layer fallback, so when the chain cannot
// run in eval mode without autograd it is an error; in training mode or when a gradient is
// recorded the f32 path runs (bf16 is inference-only).
PyramidOutput forward_pyramid(const ModuleList<FusedSequential>& blocks, const ModuleList<FusedSequential>& deblocks,
                              const Tensor& x, bool fused_inference, const std::string& label,
                              Precision precision = Precision::f32);

}  // namespace lsf::nn
