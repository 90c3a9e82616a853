// The ROI plumbing shared by two-stage heads (pcdet/models/roi_heads/roi_head_template.py;
// docs/detectors.md): the proposal layer turns the RPN's decoded boxes into per-frame ROIs --
// score = max over classes of the raw cls logit (no threshold), top NMS_PRE_MAXSIZE, rotated-BEV
// NMS, keep NMS_POST_MAXSIZE, zero-padded -- with roi_labels = argmax class + 1. No gradient.
// The method (LSF: shared ROIs, FCA, GERA) reuses Rois and the proposal layer directly.
#pragma once
#include <cstdint>
#include <vector>

#include "detectors/config/schema.h"
#include "detectors/dense_heads/anchor_head_single.h"

namespace lsf::det {

struct Rois {                   // (B, R) per frame, padded with zero boxes
    int64_t batch = 0, num_rois = 0;
    std::vector<float> boxes;   // (B, R, 7)
    std::vector<float> scores;  // (B, R) raw max cls logit, 0 for padding
    std::vector<int> labels;    // (B, R) 1-based; padding rows carry 1 (OpenPCDet: 0 + 1)
    std::vector<int64_t> count; // (B) valid rows (the first count[b] of each frame)
    const float* box(int64_t b, int64_t r) const { return boxes.data() + (b * num_rois + r) * 7; }
};

Rois proposal_layer(const PredictedBoxes& rpn, const NmsSectionConfig& nms);

}  // namespace lsf::det
