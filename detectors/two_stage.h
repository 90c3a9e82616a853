// The typed API of two-stage detectors (SECOND-IoU; PV-RCNN implements the same), for callers that
// compose the stages themselves, as the LSF teacher-student trainer does: the teacher's TRAIN
// proposals and ROI sampling on its own RNG stream, the student's BEV features pooled on those
// ROIs (differentiably, from the non-detached map) and the ROI head's embeddings of them:
//   trunk -> proposals -> sample_rois -> pool_roi_features -> roi_embeddings.
// pool_roi_features is always the 7 x 7 BEV pooling of spatial_features_2d (what FCA aligns);
// roi_embeddings takes roi_head_features, the ROI head's own pooling (for SECOND-IoU the same BEV
// pooling, for PV-RCNN the RoI-grid pooling of the keypoints, which the trunk then carries).
// Composed as SECONDNetIoU::forward_iou composes them they give its outputs bit for bit
// (tests/detectors/test_two_stage.cpp). Reached from a Detector3D through two_stage().
#pragma once
#include <optional>
#include <vector>

#include "detectors/backbones_3d/pfe/voxel_set_abstraction.h"
#include "detectors/dense_heads/point_head_simple.h"
#include "detectors/roi_heads/target_assigner/proposal_target_layer.h"
#include "detectors/second_net.h"
#include "detectors/stage_observer.h"

namespace lsf::det {

struct Batch;

enum class ProposalMode { train, test };  // MODEL.ROI_HEAD.NMS_CONFIG.TRAIN or .TEST

struct TrunkOutput {     // the first stage: everything the ROI head reads
    SECONDNetOutput rpn;  // vfe, backbone_3d, map_to_bev, backbone_2d, dense_head outputs
    std::optional<PointFeatures> keypoints;      // PV-RCNN: VoxelSetAbstraction (pfe)
    std::optional<PointHeadOutput> point_head;   // PV-RCNN: PointHeadSimple's keypoint scores
    const Tensor& bev() const { return rpn.backbone_2d.spatial_features_2d; }  // (B, C, H, W)
    // PV-RCNN only (undefined otherwise): the keypoints PVRCNNHead pools from, as its
    // roi_grid_pool takes them: (N, 4) [batch index, x, y, z] f32 (= keypoints->point_coords), and
    // (N, C) the fused keypoint features multiplied by point_head->point_cls_scores (with gradient).
    Tensor point_coords, point_features;
};

class TwoStageDetector {
public:
    virtual ~TwoStageDetector() = default;
    // The first stage, in the module's current mode (train: gradients recorded, BN batch statistics).
    virtual TrunkOutput trunk(const Batch& batch, StageObserver* observer = nullptr) = 0;
    // The proposal layer on the RPN's decoded boxes, no gradient: (B, NMS_POST_MAXSIZE) padded ROIs.
    virtual Rois proposals(const TrunkOutput& trunk, ProposalMode mode) const = 0;
    // ProposalTargetLayer: ROI_PER_IMAGE (128) ROIs per frame drawn from `rng`, with their labels.
    virtual RoiTargets sample_rois(const Rois& proposals, const std::vector<GtBoxes>& gt, Rng& rng) const = 0;
    // Bilinear G x G pooling of trunk.bev() on `rois`, (B * R, C * G * G), frame-major: what FCA
    // aligns. SECOND-IoU: its ROI head's GRID_SIZE (7); PV-RCNN: 7 x 7 (its head pools keypoints).
    // detach_bev true: no gradient to the map (SECOND-IoU's head input); false: differentiable into it.
    virtual Tensor pool_roi_features(const TrunkOutput& trunk, const Rois& rois, bool detach_bev) const = 0;
    // The ROI head's own pooled input on `rois`, what roi_embeddings takes: SECOND-IoU's is
    // pool_roi_features(trunk, rois, true); PV-RCNN's is PVRCNNHead::roi_grid_pool of
    // (trunk.point_coords, trunk.point_features), (B * R, C_sa * G^3), differentiable into the
    // keypoint features (OpenPCDet does not detach them); train mode moves its BN statistics.
    virtual Tensor roi_head_features(const TrunkOutput& trunk, const Rois& rois) = 0;
    // The ROI head's shared layers (shared_fc_layer) on roi_head_features: (B * R, SHARED_FC[-1]).
    // Train mode: BatchNorm batch statistics and dropout, as in the ROI head's own forward.
    virtual Tensor roi_embeddings(const Tensor& pooled) = 0;
    // The stream training_loss samples ROIs from (saved in checkpoints); a teacher passes its own.
    virtual Rng& roi_sampler_rng() = 0;
};

}  // namespace lsf::det
