// AnchorHeadSingle (pcdet/models/dense_heads/anchor_head_single.py + anchor_head_template.py;
// docs/detectors.md): three 1x1 convs with bias on spatial_features_2d (conv_cls A*C, conv_box A*7,
// conv_dir_cls A*NUM_DIR_BINS), computed as one GEMM over their stacked weights and permuted to
// anchor order (AnchorSet). Training: targets from the
// AxisAlignedTargetAssigner, loss = cls (sigmoid focal, alpha 0.25, gamma 2) + loc (smooth-L1
// beta 1/9 with code weights, heading as sin difference) + dir (2-bin CE), each normalised by the
// sample's positives and divided by the batch size. Inference: ResidualCoder decode + dir bins.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "detectors/config/schema.h"
#include "detectors/dense_heads/target_assigner/anchor_set.h"
#include "detectors/dense_heads/target_assigner/axis_aligned_target_assigner.h"
#include "lib/core/rng.h"
#include "nn/layers.h"
#include "nn/precision.h"

namespace lsf::det {

struct DenseHeadOutput {
    Tensor cls_preds;      // (B, N, num_class) logits, N = H * W * A anchors in AnchorSet order
    Tensor box_preds;      // (B, N, 7) ResidualCoder codes
    Tensor dir_cls_preds;  // (B, N, NUM_DIR_BINS) logits; undefined without the direction classifier
};

struct RpnLoss {  // scalars (shape ()); total = cls + loc + dir, weights applied
    Tensor total, cls, loc, dir;
};

struct PredictedBoxes {  // generate_predicted_boxes, no gradient
    int64_t batch = 0, num_anchors = 0, num_class = 0;
    std::vector<float> cls_logits;  // (B, N, num_class)
    std::vector<float> boxes;       // (B, N, 7) decoded, heading with the direction bin applied
    std::vector<int64_t> anchor_index;  // predict_boxes_above: the anchor of each row (else empty)
};

class AnchorHeadSingle : public nn::Module {
public:
    // grid: the BEV map the anchors tile (grid_info(cfg)).
    AnchorHeadSingle(const AnchorHeadConfig& cfg, const std::vector<std::string>& class_names, int64_t input_channels,
                     const sparse::GridInfo& grid, Rng& rng);

    // spatial_features_2d (B, C_in, ny, nx) f32. With inference precision bf16 and no gradient to
    // record, the three 1x1 convs take bf16 inputs and weights, accumulate in f32 and return f32.
    DenseHeadOutput forward(const Tensor& spatial_features_2d);
    void set_inference_precision(nn::Precision p) { precision_ = p; }
    std::vector<AnchorTargets> assign_targets(const std::vector<GtBoxes>& gt) const;
    RpnLoss loss(const DenseHeadOutput& out, const std::vector<AnchorTargets>& targets) const;
    PredictedBoxes predict_boxes(const DenseHeadOutput& out) const;
    // Frame b's rows of predict_boxes whose best class probability reaches min_prob (a SCORE_THRESH),
    // in anchor order: the only boxes post-processing can keep, found from the logits without
    // decoding the rest (~99 % of the anchors). batch = 1, num_anchors = the rows kept.
    PredictedBoxes predict_boxes_above(const DenseHeadOutput& out, int64_t b, double min_prob) const;

    const AnchorSet& anchors() const { return anchors_; }
    int num_class() const { return num_class_; }
    const AnchorHeadConfig& config() const { return cfg_; }

private:
    AnchorHeadConfig cfg_;
    int num_class_;
    int64_t input_channels_;
    AnchorSet anchors_;
    std::unique_ptr<AxisAlignedTargetAssigner> assigner_;
    std::shared_ptr<nn::Conv2d> conv_cls_, conv_box_, conv_dir_cls_;
    nn::Precision precision_ = nn::Precision::f32;
};

}  // namespace lsf::det
