// SECONDHead, SECOND-IoU's IoU head (ST3D pcdet/models/roi_heads/second_head.py; docs/detectors.md):
// ROIs from the proposal layer (TRAIN or TEST NMS), sampled by the ProposalTargetLayer in
// training, BEV grid pooling (7 x 7) of the detached spatial_features_2d, shared_fc_layer
// (Conv1d k1 no bias + BN1d + ReLU [+ Dropout between]) and iou_layers (make_fc_layers, last
// Conv1d with bias) -> one IoU logit per ROI. Loss: BCE-with-logits vs the ROI label, mean over
// labels >= 0, x rcnn_iou_weight. Inference boxes are the ROIs, scores sigmoid(IoU logit).
// BatchNorm: PyTorch defaults (eps 1e-5, momentum 0.1). Init xavier_normal, biases 0.
#pragma once
#include <memory>
#include <vector>

#include "detectors/config/schema.h"
#include "detectors/roi_heads/roi_grid_pool.h"
#include "detectors/roi_heads/roi_heads.h"
#include "detectors/roi_heads/target_assigner/proposal_target_layer.h"
#include "lib/core/rng.h"
#include "nn/fused/fused_sequential.h"
#include "nn/layers.h"

namespace lsf::det {

struct RoiHeadOutput {
    Rois rois;                // the ROIs scored (sampled ones in training)
    Tensor pooled_features;   // (B * R, C, G, G) f32, no gradient
    Tensor shared_features;   // (B * R, SHARED_FC[-1])
    Tensor rcnn_iou;          // (B * R, 1) IoU logits
};

class SECONDHead : public RoIHeadTemplate {
public:
    SECONDHead(const RoiHeadConfig& cfg, const sparse::GridInfo& grid, Rng& rng);
    // Pools `rois` from the detached spatial_features_2d (B, IN_CHANNEL, H, W) and scores them:
    // score(embed(pool(detached map))).
    RoiHeadOutput forward(const Tensor& spatial_features_2d, const Rois& rois);
    // The three steps: grid pooling (B * R, C, G, G), differentiable into `features` when it
    // requires grad; shared_fc_layer on (B * R, C * G * G) -> (B * R, SHARED_FC[-1]); iou_layers -> (B * R, 1).
    Tensor pool(const Tensor& features, const Rois& rois) const;
    Tensor embed(const Tensor& pooled_flat) override;
    Tensor score(const Tensor& embeddings);
    Tensor loss(const RoiHeadOutput& out, const RoiTargets& targets) const;  // rcnn_loss_iou, shape ()

private:
    sparse::GridInfo grid_;
    std::shared_ptr<nn::FusedSequential> shared_fc_layer_, iou_layers_;
};

}  // namespace lsf::det
