// VoxelSetAbstraction, PV-RCNN's voxel-to-keypoint scene encoding (OpenPCDet
// pcdet/models/backbones_3d/pfe/voxel_set_abstraction.py; docs/detectors.md): NUM_KEYPOINTS keypoints
// per frame by farthest point sampling of the raw points (or of the voxel centres), then per
// FEATURES_SOURCE: the BEV map `spatial_features` sampled bilinearly at the keypoints, and a
// StackSAModuleMSG over the raw points and over the voxel centres of x_conv1..x_conv4; the pieces
// concatenated in OpenPCDet's order (bev, raw_points, then the x_conv sources as listed) form
// point_features_before_fusion, and vsa_point_feature_fusion (Linear no bias + BatchNorm1d + ReLU)
// gives point_features. Children and state_dict names as upstream: SA_layers.<i>.mlps..., SA_rawpoints,
// vsa_point_feature_fusion.{0,1}.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "detectors/backbones_3d/spconv_backbone.h"
#include "detectors/config/schema.h"
#include "detectors/model_utils/stack_sa_module_msg.h"
#include "lib/sparse/grid_info.h"

namespace lsf::det {

struct Batch;

struct StackedPoints {           // batch_dict['points'] without the batch column
    Tensor xyz;                  // (N, 3) f32, the frames' points one after another
    Tensor features;             // (N, C_raw - 3) f32 (intensity, ...) or undefined for x, y, z only
    std::vector<int64_t> cnt;    // (B) points per frame, sums to N
};
// The processed points of a batch's frames (FrameData::points, cropped and shuffled, as OpenPCDet's).
StackedPoints stack_points(const Batch& batch);

struct PointFeatures {                    // VoxelSetAbstraction's batch_dict entries
    Tensor point_coords;                  // (B * K, 4) f32: batch index, x, y, z of the keypoints
    Tensor keypoints;                     // (B * K, 3) f32: the same x, y, z (the SA centres)
    std::vector<int64_t> keypoint_cnt;    // (B) K = NUM_KEYPOINTS per frame
    Tensor point_features_before_fusion;  // (B * K, C_cat) concatenation of the sources
    Tensor point_features;                // (B * K, NUM_OUTPUT_FEATURES) after vsa_point_feature_fusion
};

class VoxelSetAbstraction : public nn::Module {
public:
    // num_bev_features: channels of spatial_features (MAP_TO_BEV.NUM_BEV_FEATURES); num_rawpoint_features:
    // C_raw (x, y, z included); conv_channels: channels of x_conv1..x_conv4 (BACKBONE_3D.NUM_FILTERS[0..3]),
    // against which each SA layer's input width (INPUT_CHANNELS or MLPS[0][0]) is checked.
    VoxelSetAbstraction(const PfeConfig& cfg, const sparse::GridInfo& grid, int64_t num_bev_features,
                        int64_t num_rawpoint_features, const std::vector<int64_t>& conv_channels, Rng& rng,
                        DType dtype = DType::f32);
    // spatial_features (B, C_bev, H, W) at the 3-D backbone's stride; b3: its multi-scale outputs.
    PointFeatures forward(const StackedPoints& points, const Backbone3dOutput& b3, const Tensor& spatial_features);

    // The keypoints alone (get_sampled_points): (B * K) row indices into `xyz` (stacked by `cnt`), FPS
    // per frame with the repeat of a frame with fewer than K points.
    Tensor sample_keypoints(const Tensor& xyz, const std::vector<int64_t>& cnt) const;

    int64_t num_point_features() const { return cfg_.num_output_features; }                // 128
    int64_t num_point_features_before_fusion() const { return c_before_fusion_; }         // 640 (KITTI)
    const PfeConfig& config() const { return cfg_; }

private:
    Tensor interpolate_from_bev_features(const Tensor& keypoints, const std::vector<int64_t>& cnt,
                                         const Tensor& bev) const;

    PfeConfig cfg_;
    sparse::GridInfo grid_;
    DType dtype_;
    int64_t num_bev_features_ = 0, c_before_fusion_ = 0;
    int bev_stride_ = 8;                          // spatial_features_stride: VoxelBackBone8x's x/y stride
    std::vector<std::string> sa_layer_names_;     // the x_conv sources, in FEATURES_SOURCE order
    std::vector<int> downsample_;                 // their DOWNSAMPLE_FACTOR
    std::shared_ptr<nn::ModuleList<StackSAModuleMSG>> sa_layers_;
    std::shared_ptr<StackSAModuleMSG> sa_rawpoints_;  // null without the raw_points source
    std::shared_ptr<nn::Sequential> fusion_;
};

}  // namespace lsf::det
