// BaseBEVBackbone: see base_bev_backbone.h (OpenPCDet base_bev_backbone.py, UPSAMPLE_STRIDES >= 1).
#include "detectors/backbones_2d/base_bev_backbone.h"

#include "nn/fused/pyramid.h"
#include "nn/layers.h"

namespace lsf::det {

BaseBEVBackbone::BaseBEVBackbone(const BaseBEVBackboneConfig& cfg, int64_t input_channels, Rng& rng)
    : nn::Module("BaseBEVBackbone"), cfg_(cfg), input_channels_(input_channels) {
    const size_t levels = cfg.layer_nums.size();
    LSF_CHECK(levels >= 1 && cfg.layer_strides.size() == levels && cfg.num_filters.size() == levels &&
                  cfg.upsample_strides.size() == levels && cfg.num_upsample_filters.size() == levels,
              "BaseBEVBackbone: LAYER_NUMS, LAYER_STRIDES, NUM_FILTERS, UPSAMPLE_STRIDES and NUM_UPSAMPLE_FILTERS "
              "need the same length (no extra deblock)");
    blocks_ = register_module("blocks", std::make_shared<nn::ModuleList<nn::FusedSequential>>());
    deblocks_ = register_module("deblocks", std::make_shared<nn::ModuleList<nn::FusedSequential>>());
    int64_t c_in = input_channels;
    for (size_t i = 0; i < levels; ++i) {
        const int64_t c = cfg.num_filters[i], up = cfg.num_upsample_filters[i];
        const int s = cfg.upsample_strides[i];
        LSF_CHECK(s >= 1, "BaseBEVBackbone: UPSAMPLE_STRIDES < 1 (strided deblocks) is not implemented");
        auto block = std::make_shared<nn::FusedSequential>("BaseBEVBackbone.blocks." + std::to_string(i));
        block->add(std::make_shared<nn::ZeroPad2d>(1));
        block->add(std::make_shared<nn::Conv2d>(c_in, c, 3, cfg.layer_strides[i], 0, false, rng));
        block->add(std::make_shared<nn::BatchNorm2d>(c));
        block->add(std::make_shared<nn::ReLU>());
        for (int k = 0; k < cfg.layer_nums[i]; ++k) {
            block->add(std::make_shared<nn::Conv2d>(c, c, 3, 1, 1, false, rng));
            block->add(std::make_shared<nn::BatchNorm2d>(c));
            block->add(std::make_shared<nn::ReLU>());
        }
        blocks_->add(block);
        auto deblock = std::make_shared<nn::FusedSequential>("BaseBEVBackbone.deblocks." + std::to_string(i));
        deblock->add(std::make_shared<nn::ConvTranspose2d>(c, up, s, s, 0, false, rng));
        deblock->add(std::make_shared<nn::BatchNorm2d>(up));
        deblock->add(std::make_shared<nn::ReLU>());
        deblocks_->add(deblock);
        c_in = c;
        num_bev_features_ += up;
    }
}

size_t BaseBEVBackbone::int8_ranges() const {
    size_t n = 1;
    for (int l : cfg_.layer_nums) n += size_t(l) + 1;  // the strided first conv + LAYER_NUMS convs
    return n;
}

void BaseBEVBackbone::set_fused_training(bool on) {
    for (size_t i = 0; i < blocks_->size(); ++i) (*blocks_)[i].set_fused_training(on);
}

void BaseBEVBackbone::set_train_precision(nn::Precision p) {
    train_precision_ = p;
    for (size_t i = 0; i < blocks_->size(); ++i) (*blocks_)[i].set_train_precision(p);
}

Backbone2dOutput BaseBEVBackbone::forward(const Tensor& spatial_features) {
    LSF_CHECK(spatial_features.dim() == 4 && spatial_features.size(1) == input_channels_,
              "BaseBEVBackbone: expected spatial_features (B, %lld, H, W), got %s", (long long)input_channels_,
              spatial_features.str().c_str());
    nn::PyramidOutput p =
        nn::forward_pyramid(*blocks_, *deblocks_, spatial_features, fused_inference_, "BaseBEVBackbone", precision_, &int8_);
    Backbone2dOutput out;
    out.spatial_features_2d = std::move(p.out);
    out.block_outputs = std::move(p.block_outputs);
    return out;
}

}  // namespace lsf::det
