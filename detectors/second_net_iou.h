// SECONDNetIoU (ST3D pcdet/models/detectors/second_net_iou.py; docs/detectors.md): SECONDNet's
// stages plus SECONDHead. Training: RPN loss + rcnn_loss_iou on ROI_PER_IMAGE ROIs sampled from
// the TRAIN proposals. Inference: TEST proposals scored by sigmoid(IoU logit), then the usual
// post-processing (score threshold, NMS) with the ROI labels. The stages are public through the
// two-stage API (detectors/two_stage.h), which forward_iou itself is composed of.
#pragma once
#include <optional>

#include "detectors/roi_heads/second_head.h"
#include "detectors/second_net.h"
#include "detectors/two_stage.h"

namespace lsf::det {

struct SECONDNetIoUOutput {
    TrunkOutput trunk;                 // all of SECONDNet's outputs
    Rois proposals;                    // proposal layer output (TRAIN or TEST NMS)
    std::optional<RoiTargets> targets; // training: the sampled ROIs and their labels
    RoiHeadOutput roi;                 // IoU logits of the scored ROIs
};

struct SECONDNetIoULoss {  // scalars; total = rpn.total + rcnn_iou
    RpnLoss rpn;
    Tensor rcnn_iou, total;
};

class SECONDNetIoU : public SECONDNet, public TwoStageDetector {
public:
    SECONDNetIoU(const DetectorConfig& cfg, Rng& rng);
    // gt is required in training mode (ROI sampling); ignored in eval mode.
    SECONDNetIoUOutput forward_iou(const std::vector<const sparse::Voxels*>& frames, const std::vector<GtBoxes>* gt,
                                   StageObserver* observer = nullptr);
    SECONDNetIoULoss loss(const SECONDNetIoUOutput& out, const std::vector<GtBoxes>& gt) const;
    std::vector<Detections> post_processing(const SECONDNetIoUOutput& out) const;

    // TwoStageDetector (see two_stage.h).
    TrunkOutput trunk(const Batch& batch, StageObserver* observer = nullptr) override;
    Rois proposals(const TrunkOutput& trunk, ProposalMode mode) const override;
    RoiTargets sample_rois(const Rois& proposals, const std::vector<GtBoxes>& gt, Rng& rng) const override;
    Tensor pool_roi_features(const TrunkOutput& trunk, const Rois& rois, bool detach_bev) const override;
    Tensor roi_head_features(const TrunkOutput& trunk, const Rois& rois) override {
        return pool_roi_features(trunk, rois, true);
    }
    Tensor roi_embeddings(const Tensor& pooled) override;
    Rng& roi_sampler_rng() override { return sampler_; }  // saved with checkpoints

    SECONDHead& roi_head() { return *roi_head_; }

private:
    std::shared_ptr<SECONDHead> roi_head_;
    Rng sampler_;
};

}  // namespace lsf::det
