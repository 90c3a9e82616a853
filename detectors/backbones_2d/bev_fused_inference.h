// The eval-mode, no-autograd path of BaseBEVBackbone: each [ZeroPad2d] Conv2d / ConvTranspose2d +
// BatchNorm2d + ReLU group folded into one convolution (w' = w * gamma / sqrt(var + eps) per output
// channel, b' = beta - mean * gamma / sqrt(var + eps)) and the whole backbone run as one oneDNN chain
// with blocked activations (lib/kernels/conv2d_chain_onednn.h). Same function as the unfused
// modules up to f32 rounding (tests/detectors/test_fused_bev.cpp); no gradient is recorded.
#pragma once
#include "detectors/backbones_2d/base_bev_backbone.h"

namespace lsf::det {

// Fills *out from spatial_features (B, C, H, W) f32; false (out untouched) when the layers are not
// all (pad) conv + BN + ReLU groups, oneDNN is not built in, or it has no primitive for a layer.
bool bev_forward_fused_inference(nn::ModuleList<nn::Sequential>& blocks, nn::ModuleList<nn::Sequential>& deblocks,
                                 const Tensor& spatial_features, Backbone2dOutput* out);

}  // namespace lsf::det
