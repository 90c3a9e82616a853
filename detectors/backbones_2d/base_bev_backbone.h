// BaseBEVBackbone (pcdet/models/backbones_2d/base_bev_backbone.py; docs/detectors.md): per level a
// block [ZeroPad2d(1), Conv3x3 stride s (no bias), BN, ReLU, LAYER_NUMS x (Conv3x3, BN, ReLU)] and
// a deblock [ConvTranspose2d k = s = UPSAMPLE_STRIDE (no bias), BN, ReLU]; the deblock outputs are
// concatenated into spatial_features_2d. Module names match OpenPCDet's state_dict
// (blocks.0.1.weight, deblocks.1.0.weight, ...). BN eps 1e-3, momentum 0.01. The blocks and deblocks
// are nn::FusedSequential and the forward is nn::forward_pyramid (nn/fused/): one oneDNN chain in
// eval mode without autograd, each block one autograd op in training mode.
// set_fused_inference(false) / set_fused_training(false) force the layer-by-layer path;
// set_inference_precision(bf16) runs the eval chain in bf16 (nn/precision.h, docs/performance.md),
// int8 the quantised chain once int8() is calibrated.
#pragma once
#include <memory>
#include <vector>

#include "detectors/config/schema.h"
#include "lib/core/rng.h"
#include "nn/fused/fused_sequential.h"
#include "nn/fused/pyramid.h"
#include "nn/module.h"
#include "nn/precision.h"

namespace lsf::det {

struct Backbone2dOutput {
    Tensor spatial_features_2d;       // (B, sum NUM_UPSAMPLE_FILTERS, H / s, W / s), s = the BEV stride factor
    std::vector<Tensor> block_outputs;  // per level (B, NUM_FILTERS[i], H_i, W_i) (spatial_features_%dx)
};

class BaseBEVBackbone : public nn::Module {
public:
    BaseBEVBackbone(const BaseBEVBackboneConfig& cfg, int64_t input_channels, Rng& rng);
    // spatial_features (B, input_channels, H, W) f32 (HeightCompression's output).
    Backbone2dOutput forward(const Tensor& spatial_features);
    int64_t num_bev_features() const { return num_bev_features_; }
    int64_t input_channels() const { return input_channels_; }
    void set_fused_inference(bool on) { fused_inference_ = on; }
    void set_fused_training(bool on);
    void set_inference_precision(nn::Precision p) { precision_ = p; }
    nn::Precision inference_precision() const { return precision_; }
    // int8 (nn/fused/pyramid.h, Int8Pyramid): the calibration state and the quantised chain.
    nn::Int8Pyramid& int8() { return int8_; }
    const nn::Int8Pyramid& int8() const { return int8_; }
    // The number of calibrated ranges its int8 chain takes: the input, then every block conv.
    size_t int8_ranges() const;
    // bf16: every block's training chain in bf16 mixed precision (nn/fused/train_chain.h).
    void set_train_precision(nn::Precision p);
    nn::Precision train_precision() const { return train_precision_; }

private:
    BaseBEVBackboneConfig cfg_;
    int64_t input_channels_, num_bev_features_ = 0;
    bool fused_inference_ = true;
    nn::Precision precision_ = nn::Precision::f32, train_precision_ = nn::Precision::f32;
    std::shared_ptr<nn::ModuleList<nn::FusedSequential>> blocks_, deblocks_;
    nn::Int8Pyramid int8_;
};

}  // namespace lsf::det
