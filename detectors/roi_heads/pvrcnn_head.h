// PVRCNNHead, PV-RCNN's second stage (OpenPCDet pcdet/models/roi_heads/pvrcnn_head.py with
// roi_head_template.py; docs/detectors.md): for each ROI a GRID_SIZE^3 grid of points in the ROI's
// frame ((idx + 0.5) / G * size - size / 2, rotated by the heading, plus the centre); the RoI-grid
// set abstraction (StackSAModuleMSG over the keypoints: ROI_GRID_POOL's MLPS, POOL_RADIUS, NSAMPLE,
// max pooling) gives every grid point C_sa channels, flattened channel-major (C_sa * G^3); then
// shared_fc_layer, cls_layers (-> 1 logit) and reg_layers (-> 7 ResidualCoder codes relative to the
// ROI). Losses: BCE on sigmoid(cls) vs the IoU-based ROI label, smooth-L1 (beta 1/9) of the codes
// of the canonical GT on reg-valid ROIs, and the corner loss of the decoded boxes. Inference: boxes
// decoded against the ROI, scores sigmoid(cls) (the cls branch is trained on IoU targets).
// The keypoints (point_coords, point_features already weighted by the point head's scores) come
// from VoxelSetAbstraction and PointHeadSimple; the ROIs from the proposal layer / ProposalTargetLayer.
#pragma once
#include <memory>
#include <vector>

#include "detectors/config/schema.h"
#include "detectors/model_utils/post_processing.h"
#include "detectors/model_utils/stack_sa_module_msg.h"
#include "detectors/roi_heads/roi_heads.h"
#include "lib/core/rng.h"
#include "nn/fused/fused_sequential.h"

namespace lsf::det {

struct PVRCNNHeadOutput {
    Rois rois;               // the ROIs scored (the sampled ones in training)
    Tensor pooled_features;  // (B * R, C_sa * G^3) channel-major, index c * G^3 + (ix * G + iy) * G + iz
    Tensor shared_features;  // (B * R, SHARED_FC[-1]): GERA's embeddings
    Tensor rcnn_cls;         // (B * R, 1) logits
    Tensor rcnn_reg;         // (B * R, 7) ResidualCoder codes against (0, 0, 0, dx, dy, dz, 0) of the ROI
};

struct PVRCNNHeadLoss {  // scalars; total = cls + reg + corner (rcnn_loss of roi_head_template.get_loss)
    Tensor rcnn_loss_cls, rcnn_loss_reg, rcnn_loss_corner, total;
    int64_t fg = 0;      // reg-valid ROIs
};

class PVRCNNHead : public RoIHeadTemplate {
public:
    // input_channels: the keypoint features' C (VoxelSetAbstraction NUM_OUTPUT_FEATURES).
    PVRCNNHead(const RoiHeadConfig& cfg, int64_t input_channels, Rng& rng);

    // point_coords (N, 4) f32 [batch index, x, y, z], rows grouped by frame in increasing order;
    // point_features (N, C). rois: (B, R) as from the proposal layer or the ProposalTargetLayer.
    PVRCNNHeadOutput forward(const Tensor& point_coords, const Tensor& point_features, const Rois& rois);
    // The steps of forward: roi_grid_pool -> (B * R, C_sa * G^3), differentiable into point_features
    // and the SA parameters (train mode: BN batch statistics over every grouped position); embed
    // (shared_fc_layer); cls and reg branches.
    Tensor roi_grid_pool(const Tensor& point_coords, const Tensor& point_features, const Rois& rois);
    Tensor embed(const Tensor& pooled_flat) override;
    Tensor cls(const Tensor& embeddings);  // (B * R, 1)
    Tensor reg(const Tensor& embeddings);  // (B * R, 7)

    PVRCNNHeadLoss loss(const PVRCNNHeadOutput& out, const RoiTargets& targets) const;
    // generate_predicted_boxes: (B, R, 7) boxes in the LiDAR frame, no gradient.
    std::vector<float> predicted_boxes(const Rois& rois, const Tensor& rcnn_reg) const;
    // Class-agnostic post-processing of the refined boxes, score sigmoid(rcnn_cls), the ROI labels.
    std::vector<Detections> post_processing(const PVRCNNHeadOutput& out, const PostProcessingConfig& pp) const;

    // ROIs per pass of the grid pooling in eval mode (memory; 0: all at once). Same bits either way.
    void set_roi_chunk(int64_t rois) { roi_chunk_ = rois; }
    int64_t roi_chunk() const { return roi_chunk_; }
    int64_t pooled_channels() const { return roi_grid_pool_layer_->out_channels(); }
    StackSAModuleMSG& roi_grid_pool_layer() { return *roi_grid_pool_layer_; }

private:
    int64_t input_channels_;
    int64_t roi_chunk_ = 16;
    std::shared_ptr<StackSAModuleMSG> roi_grid_pool_layer_;
    std::shared_ptr<nn::FusedSequential> shared_fc_layer_, cls_layers_, reg_layers_;
};

// get_global_grid_points_of_roi: (n, G^3, 3) f32, grid points in the order of
// ones((G, G, G)).nonzero() (x index slowest, z fastest), computed in float as upstream.
std::vector<float> roi_grid_points(const float* boxes, int64_t n, int grid_size);

// point_coords (N, 4) [batch index, x, y, z] -> xyz (N, 3) f32 and the per-frame counts; the batch
// indices must be whole numbers in [0, batch), non-decreasing (stacked frames).
void split_point_coords(const Tensor& point_coords, int64_t batch, Tensor* xyz, std::vector<int64_t>* xyz_cnt);

// (B * R * G^3, C) grid-point features -> (B * R, C * G^3): OpenPCDet's permute(0, 2, 1).view.
Tensor flatten_roi_grid(const Tensor& pooled, int64_t grid_points);

// loss_utils.get_corner_loss_lidar: pred (N, 7) (differentiable), gt (N, 7) -> (N): the mean over
// the 8 corners of smooth-L1 (beta 1) of min(|corner - gt corner|, |corner - flipped-gt corner|),
// the flipped GT's heading + pi.
Tensor get_corner_loss_lidar(const Tensor& pred, const Tensor& gt);

// The ResidualCoder decode of codes (F, 7) against anchors (0, 0, 0, dx, dy, dz, heading) of the
// ROIs, rotated by the ROI heading and moved to the ROI centre, in differentiable ops: the boxes
// the corner loss compares (roi_head_template.get_box_reg_layer_loss). rois (F, 7) constants.
Tensor decode_roi_boxes(const Tensor& codes, const std::vector<float>& rois);

}  // namespace lsf::det
