// The module side of OpenPCDet's RoIHeadTemplate (pcdet/models/roi_heads/roi_head_template.py; the
// proposal layer is roi_head_template.h) and the one factory of ROI heads, chosen by
// MODEL.ROI_HEAD.NAME as pcdet/models/roi_heads/__init__.py: SECONDHead (SECOND-IoU) or PVRCNNHead.
// A detector builds its head here and takes the type it composes with roi_head_cast, which names
// the detector and the configured NAME when they do not fit.
#pragma once
#include <memory>
#include <string>

#include "detectors/config/schema.h"
#include "detectors/roi_heads/target_assigner/proposal_target_layer.h"
#include "lib/core/check.h"
#include "lib/core/rng.h"
#include "lib/sparse/grid_info.h"
#include "nn/module.h"

namespace lsf::det {

class RoIHeadTemplate : public nn::Module {
public:
    RoIHeadTemplate(const char* type, const RoiHeadConfig& cfg)
        : nn::Module(type), cfg_(cfg), target_layer_(cfg.target_config) {}
    const RoiHeadConfig& config() const { return cfg_; }
    const ProposalTargetLayer& target_layer() const { return target_layer_; }
    // shared_fc_layer on pooled ROI features (B * R, pooled channels) -> (B * R, SHARED_FC[-1]): the
    // embeddings the LSF method (GERA) aligns. Train mode: BN batch statistics and dropout.
    virtual Tensor embed(const Tensor& pooled_flat) = 0;

protected:
    RoiHeadConfig cfg_;
    ProposalTargetLayer target_layer_;
};

// What the heads are built from: SECONDHead reads the BEV grid (its ROI_GRID_POOL is checked against
// it), PVRCNNHead the channel count of the keypoint features (VoxelSetAbstraction's
// NUM_OUTPUT_FEATURES; OpenPCDet's input_channels = num_point_features).
std::shared_ptr<RoIHeadTemplate> build_roi_head(const RoiHeadConfig& cfg, const sparse::GridInfo& grid,
                                                int64_t point_feature_channels, Rng& rng);

template <class H> std::shared_ptr<H> roi_head_cast(const std::shared_ptr<RoIHeadTemplate>& head, const char* detector) {
    std::shared_ptr<H> h = std::dynamic_pointer_cast<H>(head);
    LSF_CHECK(h != nullptr, "%s cannot use MODEL.ROI_HEAD NAME %s", detector, head->config().name.c_str());
    return h;
}

}  // namespace lsf::det
