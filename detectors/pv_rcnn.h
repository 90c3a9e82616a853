// PVRCNN (OpenPCDet pcdet/models/detectors/pv_rcnn.py; docs/detectors.md): SECONDNet's stages (vfe,
// backbone_3d, map_to_bev, backbone_2d, dense_head), then VoxelSetAbstraction (pfe) on the raw points,
// the sparse levels and spatial_features, PointHeadSimple (point_head) on the keypoints, and
// PVRCNNHead (roi_head) on the proposals (the ROIs sampled by the ProposalTargetLayer in training)
// with the keypoint features weighted by sigmoid(point score). Training loss = RPN + point_loss_cls +
// rcnn_loss (cls, reg, corner); inference = the refined ROIs scored sigmoid(rcnn_cls), then
// post-processing. OpenPCDet runs pfe before backbone_2d; neither reads the other, so running it after
// dense_head gives the same values. Children carry OpenPCDet's names (state_dict keys match; their
// order puts pfe after dense_head). Two-stage API: detectors/two_stage.h.
#pragma once
#include <optional>

#include "detectors/roi_heads/pvrcnn_head.h"
#include "detectors/second_net.h"
#include "detectors/two_stage.h"

namespace lsf::det {

struct PVRCNNOutput {
    TrunkOutput trunk;                  // RPN, keypoints (pfe) and their scores (point_head)
    Rois proposals;                     // proposal layer output (TRAIN or TEST NMS)
    std::optional<RoiTargets> targets;  // training: the sampled ROIs and their labels
    PVRCNNHeadOutput roi;               // the ROI head on the scored ROIs
};

struct PVRCNNLoss {  // scalars; total = rpn.total + point_loss_cls + rcnn.total
    RpnLoss rpn;
    Tensor point_loss_cls;
    PVRCNNHeadLoss rcnn;
    Tensor total;
};

class PVRCNN : public SECONDNet, public TwoStageDetector {
public:
    PVRCNN(const DetectorConfig& cfg, Rng& rng);
    // gt is required in training mode (ROI sampling); ignored in eval mode.
    PVRCNNOutput forward_pv(const Batch& batch, const std::vector<GtBoxes>* gt, StageObserver* observer = nullptr);
    PVRCNNLoss loss(const PVRCNNOutput& out, const std::vector<GtBoxes>& gt) const;
    std::vector<Detections> post_processing(const PVRCNNOutput& out) const;

    // TwoStageDetector (see two_stage.h). trunk runs up to point_head and fills point_coords and
    // point_features (scored) for the ROI head.
    TrunkOutput trunk(const Batch& batch, StageObserver* observer = nullptr) override;
    Rois proposals(const TrunkOutput& trunk, ProposalMode mode) const override;
    RoiTargets sample_rois(const Rois& proposals, const std::vector<GtBoxes>& gt, Rng& rng) const override;
    Tensor pool_roi_features(const TrunkOutput& trunk, const Rois& rois, bool detach_bev) const override;
    Tensor roi_head_features(const TrunkOutput& trunk, const Rois& rois) override;
    Tensor roi_embeddings(const Tensor& pooled) override;
    Rng& roi_sampler_rng() override { return sampler_; }

    VoxelSetAbstraction& pfe() { return *pfe_; }
    PointHeadSimple& point_head() { return *point_head_; }
    PVRCNNHead& roi_head() { return *roi_head_; }
    static constexpr int kFcaGridSize = 7;  // pool_roi_features: the BEV grid FCA aligns

private:
    std::shared_ptr<VoxelSetAbstraction> pfe_;
    std::shared_ptr<PointHeadSimple> point_head_;
    std::shared_ptr<PVRCNNHead> roi_head_;
    Rng sampler_;
};

}  // namespace lsf::det
