// SECONDNetIoU (ST3D pcdet/models/detectors/second_net_iou.py; docs/detectors.md): SECONDNet's
// stages plus SECONDHead. Training: RPN loss + rcnn_loss_iou on ROI_PER_IMAGE ROIs sampled from
// the TRAIN proposals. Inference: TEST proposals scored by sigmoid(IoU logit), then the usual
// post-processing (score threshold, NMS) with the ROI labels. The ROI pieces (proposal_layer,
// ProposalTargetLayer, bev_roi_grid_pool) are separate modules the LSF trainer reuses.
#pragma once
#include <optional>

#include "detectors/roi_heads/second_head.h"
#include "detectors/second_net.h"

namespace lsf::det {

struct SecondNetIouOutput {
    SecondNetOutput rpn;               // all of SECONDNet's outputs
    Rois proposals;                    // proposal layer output (TRAIN or TEST NMS)
    std::optional<RoiTargets> targets; // training: the sampled ROIs and their labels
    RoiHeadOutput roi;                 // IoU logits of the scored ROIs
};

struct SecondNetIouLoss {  // scalars; total = rpn.total + rcnn_iou
    RpnLoss rpn;
    Tensor rcnn_iou, total;
};

class SECONDNetIoU : public SECONDNet {
public:
    SECONDNetIoU(const DetectorConfig& cfg, Rng& rng);
    // gt is required in training mode (ROI sampling); ignored in eval mode.
    SecondNetIouOutput forward_iou(const std::vector<const sparse::Voxels*>& frames, const std::vector<GtBoxes>* gt);
    SecondNetIouLoss loss(const SecondNetIouOutput& out, const std::vector<GtBoxes>& gt) const;
    std::vector<Detections> post_processing(const SecondNetIouOutput& out) const;

    SECONDHead& roi_head() { return *roi_head_; }
    Rng& sampler_rng() { return sampler_; }  // ROI sampling stream (save it with checkpoints)

private:
    std::shared_ptr<SECONDHead> roi_head_;
    Rng sampler_;
};

}  // namespace lsf::det
