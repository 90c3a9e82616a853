// SECONDNet (pcdet/models/detectors/second_net.py; docs/detectors.md): MeanVFE -> VoxelBackBone8x ->
// HeightCompression -> BaseBEVBackbone -> AnchorHeadSingle, training loss = the RPN loss, inference
// = decoded anchors + post-processing. Children carry OpenPCDet's names (vfe, backbone_3d,
// map_to_bev_module, backbone_2d, dense_head), so state_dict keys match pcdet checkpoints. The
// forward reports each stage to an optional StageObserver (detectors/stage_observer.h).
#pragma once
#include <memory>
#include <vector>

#include "detectors/backbones_2d/base_bev_backbone.h"
#include "detectors/backbones_2d/map_to_bev/height_compression.h"
#include "detectors/backbones_3d/spconv_backbone.h"
#include "detectors/backbones_3d/vfe/mean_vfe.h"
#include "detectors/config/schema.h"
#include "detectors/dense_heads/anchor_head_single.h"
#include "detectors/model_utils/post_processing.h"
#include "detectors/stage_observer.h"

namespace lsf::det {

struct SECONDNetOutput {  // everything the loss and post-processing need, plus the trace
    VoxelFeatures voxels;
    Backbone3dOutput backbone_3d;
    Tensor spatial_features;  // (B, NUM_BEV_FEATURES, H, W) HeightCompression output
    Backbone2dOutput backbone_2d;
    DenseHeadOutput rpn;
};

class SECONDNet : public nn::Module {
public:
    SECONDNet(const DetectorConfig& cfg, Rng& rng);
    // frames: voxelised with voxel_config(cfg, grid()) (datasets/processor/data_processor.h).
    SECONDNetOutput forward(const std::vector<const sparse::Voxels*>& frames, StageObserver* observer = nullptr);
    RpnLoss loss(const SECONDNetOutput& out, const std::vector<GtBoxes>& gt) const;  // get_training_loss
    std::vector<Detections> post_processing(const SECONDNetOutput& out) const;

    const DetectorConfig& config() const { return cfg_; }
    const sparse::GridInfo& grid() const { return grid_; }  // grid_info(config()), made once here
    AnchorHeadSingle& dense_head() { return *dense_head_; }
    // The arithmetic of eval-mode forwards (nn/precision.h): bf16 runs BaseBEVBackbone and
    // AnchorHeadSingle's convs in bf16 with f32 accumulation; the sparse 3-D stages, the box decoding
    // and post-processing stay f32. bf16 throws lsf::Error on CPUs without AVX512_BF16 (or with
    // LSF_FORCE_NO_BF16=1) and in builds without oneDNN. int8 runs BaseBEVBackbone's quantised chain
    // (the head stays f32; docs/performance.md, "int8 inference"): it needs AVX512_VNNI
    // (LSF_FORCE_NO_VNNI=1 switches it off) and a calibration (backbone_2d().int8()) first.
    void set_inference_precision(nn::Precision p);
    nn::Precision inference_precision() const { return backbone_2d_->inference_precision(); }
    // The arithmetic of training (OPTIMIZATION.PRECISION): bf16 runs BaseBEVBackbone's training
    // chains in bf16 mixed precision; everything else, the weights and the gradients stay f32.
    // Throws as set_inference_precision does.
    void set_train_precision(nn::Precision p);
    nn::Precision train_precision() const { return backbone_2d_->train_precision(); }
    BaseBEVBackbone& backbone_2d() { return *backbone_2d_; }
    const BaseBEVBackbone& backbone_2d() const { return *backbone_2d_; }

protected:
    SECONDNet(const DetectorConfig& cfg, Rng& rng, const char* type_name);  // for SECONDNetIoU
    // vfe .. dense_head, shared with SECONDNetIoU (its trunk).
    SECONDNetOutput forward_rpn(const std::vector<const sparse::Voxels*>& frames, StageObserver* observer);

    DetectorConfig cfg_;
    sparse::GridInfo grid_;
    std::shared_ptr<MeanVFE> vfe_;
    std::shared_ptr<VoxelBackBone8x> backbone_3d_;
    std::shared_ptr<HeightCompression> map_to_bev_;
    std::shared_ptr<BaseBEVBackbone> backbone_2d_;
    std::shared_ptr<AnchorHeadSingle> dense_head_;
};

}  // namespace lsf::det
