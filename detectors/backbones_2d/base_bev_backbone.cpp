// BaseBEVBackbone: see base_bev_backbone.h (OpenPCDet base_bev_backbone.py, UPSAMPLE_STRIDES >= 1).
#include "detectors/backbones_2d/base_bev_backbone.h"

#include "detectors/backbones_2d/bev_fused_inference.h"
#include "detectors/backbones_2d/bev_fused_train.h"
#include "detectors/model_utils/fused_sequential.h"
#include "lib/ops/ops.h"
#include "nn/layers.h"

namespace lsf::det {

BaseBEVBackbone::BaseBEVBackbone(const BaseBEVBackboneConfig& cfg, int64_t input_channels, Rng& rng)
    : nn::Module("BaseBEVBackbone"), cfg_(cfg), input_channels_(input_channels) {
    const size_t levels = cfg.layer_nums.size();
    LSF_CHECK(levels >= 1 && cfg.layer_strides.size() == levels && cfg.num_filters.size() == levels &&
                  cfg.upsample_strides.size() == levels && cfg.num_upsample_filters.size() == levels,
              "BaseBEVBackbone: LAYER_NUMS, LAYER_STRIDES, NUM_FILTERS, UPSAMPLE_STRIDES and NUM_UPSAMPLE_FILTERS "
              "need the same length (no extra deblock)");
    blocks_ = register_module("blocks", std::make_shared<nn::ModuleList<nn::Sequential>>());
    deblocks_ = register_module("deblocks", std::make_shared<nn::ModuleList<nn::Sequential>>());
    int64_t c_in = input_channels;
    for (size_t i = 0; i < levels; ++i) {
        const int64_t c = cfg.num_filters[i], up = cfg.num_upsample_filters[i];
        const int s = cfg.upsample_strides[i];
        LSF_CHECK(s >= 1, "BaseBEVBackbone: UPSAMPLE_STRIDES < 1 (strided deblocks) is not implemented");
        auto block = std::make_shared<nn::Sequential>();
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
        auto deblock = std::make_shared<nn::Sequential>();
        deblock->add(std::make_shared<nn::ConvTranspose2d>(c, up, s, s, 0, false, rng));
        deblock->add(std::make_shared<nn::BatchNorm2d>(up));
        deblock->add(std::make_shared<nn::ReLU>());
        deblocks_->add(deblock);
        c_in = c;
        num_bev_features_ += up;
    }
}

bool BaseBEVBackbone::records_grad(const Tensor& x) const {
    if (!grad_enabled()) return false;
    if (x.requires_grad()) return true;
    for (const nn::NamedTensor& p : named_parameters())
        if (p.tensor.requires_grad()) return true;
    return false;
}

Backbone2dOutput BaseBEVBackbone::forward(const Tensor& spatial_features) {
    LSF_CHECK(spatial_features.dim() == 4 && spatial_features.size(1) == input_channels_,
              "BaseBEVBackbone: expected spatial_features (B, %lld, H, W), got %s", (long long)input_channels_,
              spatial_features.str().c_str());
    Backbone2dOutput out;
    if (fused_inference_ && !is_training() && !records_grad(spatial_features) &&
        bev_forward_fused_inference(*blocks_, *deblocks_, spatial_features, &out))
        return out;
    std::vector<Tensor> ups;
    Tensor x = spatial_features;
    for (size_t i = 0; i < blocks_->size(); ++i) {
        Tensor y;
        x = fused_training_ && is_training() && block_forward_fused_train((*blocks_)[i], x, &y)
                ? y
                : forward_fused((*blocks_)[i], x);
        out.block_outputs.push_back(x);
        ups.push_back(forward_fused((*deblocks_)[i], x));
    }
    for (size_t i = 1; i < ups.size(); ++i)
        LSF_CHECK(ups[i].size(2) == ups[0].size(2) && ups[i].size(3) == ups[0].size(3),
                  "BaseBEVBackbone: deblock %zu gives %s, deblock 0 gives %s (input H, W must divide the strides)",
                  i, ups[i].str().c_str(), ups[0].str().c_str());
    out.spatial_features_2d = ups.size() == 1 ? ups[0] : concat(ups, 1);
    return out;
}

}  // namespace lsf::det
