// PointHeadSimple, PV-RCNN's keypoint segmentation head (OpenPCDet pcdet/models/dense_heads/
// point_head_simple.py + point_head_template.py; docs/detectors.md): cls_layers = make_fc_layers
// (CLS_FC: Linear no bias + BatchNorm1d (PyTorch defaults eps 1e-5, momentum 0.1) + ReLU each, then
// Linear with bias to num_class = 1 when CLASS_AGNOSTIC) on point_features_before_fusion (or
// point_features); point_cls_scores = max over classes of sigmoid(logits), differentiable (the RoI
// head weights the keypoint features by it). Targets (assign_stack_targets, set_ignore_flag): a
// keypoint inside a GT box is foreground (1, or the box's class when not class-agnostic); one inside
// the box enlarged by GT_EXTRA_WIDTH (added to dx, dy, dz) but in no GT box is ignored (-1); else 0.
// Loss: sigmoid focal loss (alpha 0.25, gamma 2), positives and negatives weighted 1 / max(#pos, 1),
// summed over the batch (no division by the batch size), x point_cls_weight. Init: PyTorch defaults.
#pragma once
#include <memory>
#include <vector>

#include "detectors/config/schema.h"
#include "detectors/dense_heads/target_assigner/axis_aligned_target_assigner.h"
#include "lib/core/rng.h"
#include "nn/layers.h"

namespace lsf::det {

struct PointHeadOutput {
    Tensor point_cls_preds;   // (N, num_class) logits
    Tensor point_cls_scores;  // (N) max_c sigmoid(logit), with its gradient
};

class PointHeadSimple : public nn::Module {
public:
    // input_channels: VSA's num_point_features_before_fusion (USE_POINT_FEATURES_BEFORE_FUSION) or
    // num_point_features; num_class: 1 when CLASS_AGNOSTIC, else the number of CLASS_NAMES.
    PointHeadSimple(const PointHeadConfig& cfg, int64_t num_class, int64_t input_channels, Rng& rng,
                    DType dtype = DType::f32);
    // features (N, input_channels): the VSA tensor chosen by USE_POINT_FEATURES_BEFORE_FUSION.
    PointHeadOutput forward(const Tensor& features);
    // point_cls_labels (N) of the keypoints point_coords (N, 4: batch index, x, y, z) against each
    // frame's boxes: -1 ignored, 0 background, k >= 1 foreground (class k, or 1 when num_class = 1).
    std::vector<int32_t> assign_targets(const Tensor& point_coords, const std::vector<GtBoxes>& gt) const;
    // point_loss_cls, shape ().
    Tensor loss(const PointHeadOutput& out, const std::vector<int32_t>& point_cls_labels) const;

    const PointHeadConfig& config() const { return cfg_; }
    int64_t num_class() const { return num_class_; }

private:
    PointHeadConfig cfg_;
    int64_t num_class_, input_channels_;
    std::shared_ptr<nn::Sequential> cls_layers_;
};

}  // namespace lsf::det
