// ProposalTargetLayer (pcdet/models/roi_heads/target_assigner/proposal_target_layer.py, ST3D's
// raw_roi_iou; docs/detectors.md): per frame, 3-D IoU of every ROI (padding included, as OpenPCDet)
// with the same-class GT; ROI_PER_IMAGE ROIs sampled: fg (IoU >= min(REG_FG, CLS_FG)) without
// replacement up to FG_RATIO, bg with replacement, HARD_BG_RATIO from [CLS_BG_THRESH_LO, REG_FG).
// Labels: reg_valid = IoU > REG_FG_THRESH; cls label = IoU (raw_roi_iou) or the roi_iou ramp.
// Ignored GT (negative label -k, GtBoxes): it matches class-k ROIs like any box; an ROI whose best GT
// it is, with IoU >= CLS_BG_THRESH, gets cls label -1 and reg_valid 0 (sampling is unchanged).
// (ST3D's published layer compares labels exactly, so there an ignored box matches no ROI.)
// Also the canonical GT of each ROI (assign_targets of SECONDHead / PVRCNNHead). Seeded.
// Non-finite or degenerate (NaN-IoU) proposals, which only a diverged model makes, throw
// DivergedError (train_utils/divergence.h): the training loop stops with its divergence message.
#pragma once
#include <vector>

#include "detectors/config/schema.h"
#include "detectors/dense_heads/target_assigner/axis_aligned_target_assigner.h"
#include "detectors/roi_heads/roi_head_template.h"
#include "lib/core/rng.h"

namespace lsf::det {

struct RoiTargets {
    Rois rois;                        // the sampled ROIs (B, ROI_PER_IMAGE), count = ROI_PER_IMAGE
    std::vector<float> ious;          // (B, R) max 3-D IoU with a same-class GT
    std::vector<float> gt_of_rois;    // (B, R, 8) assigned GT box + label (a zero row when no GT)
    std::vector<float> gt_canonical;  // (B, R, 7) GT in the ROI's frame, heading in [-pi/2, pi/2]
    std::vector<int> reg_valid;       // (B, R) IoU > REG_FG_THRESH
    std::vector<float> cls_labels;    // (B, R) IoU-head targets in [0, 1]; -1 = ignored (ignored GT)
};

class ProposalTargetLayer {
public:
    explicit ProposalTargetLayer(const ProposalTargetConfig& cfg) : cfg_(cfg) {}
    RoiTargets forward(const Rois& rois, const std::vector<GtBoxes>& gt, Rng& rng) const;
    // subsample_rois on one frame's max IoUs: the chosen row indices (size ROI_PER_IMAGE).
    std::vector<int64_t> subsample(const std::vector<float>& max_iou, Rng& rng) const;

private:
    ProposalTargetConfig cfg_;
};

}  // namespace lsf::det
