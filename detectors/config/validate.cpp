// validate_config: the cross-key checks a model builder relies on (known module NAMEs, list
// lengths, one anchor config per class, the BEV stride the anchors and ROI pooling assume, the
// HeightCompression channel count implied by the grid height). Mirrors the asserts scattered
// through OpenPCDet's module constructors, gathered in one place with readable messages.
#include <algorithm>
#include <cmath>
#include <set>

#include "detectors/config/config.h"
#include "lib/core/check.h"

namespace lsf::det {
namespace {

struct Checker {
    const DetectorConfig& c;
    void operator()(bool ok, const char* key, const std::string& msg) const {
        if (!ok) throw Error("config " + c.source_file + ": " + key + ": " + msg);
    }
};

// The depth (z) of VoxelBackBone8x's output for a sparse grid height d (docs/detectors.md).
int backbone_out_depth(int d) {
    auto out = [](int in, int k, int s, int p) { return (in + 2 * p - k) / s + 1; };
    d = out(d, 3, 2, 1);  // conv2
    d = out(d, 3, 2, 1);  // conv3
    d = out(d, 3, 2, 0);  // conv4 (pad 0 in z)
    return out(d, 3, 2, 0);  // conv_out (3, 1, 1) stride (2, 1, 1)
}

void check_data(const DetectorConfig& c, const Checker& check) {
    const DataConfig& d = c.data_config;
    check(d.point_cloud_range.size() == 6, "DATA_CONFIG.POINT_CLOUD_RANGE", "needs 6 values");
    for (int i = 0; i < 3; ++i)
        check(d.point_cloud_range[i] < d.point_cloud_range[i + 3], "DATA_CONFIG.POINT_CLOUD_RANGE", "min >= max");
    const DataProcessorConfig& v = voxel_processor(c);
    check(v.voxel_size.size() == 3 && v.voxel_size[0] > 0 && v.voxel_size[1] > 0 && v.voxel_size[2] > 0,
          "DATA_PROCESSOR.VOXEL_SIZE", "needs 3 positive values");
    check(v.max_points_per_voxel > 0, "DATA_PROCESSOR.MAX_POINTS_PER_VOXEL", "must be > 0");
    check(v.max_number_of_voxels.train > 0 && v.max_number_of_voxels.test > 0,
          "DATA_PROCESSOR.MAX_NUMBER_OF_VOXELS", "must be > 0");
    const auto& used = d.point_feature_encoding.used_feature_list;
    check(used.size() >= 3 && used[0] == "x" && used[1] == "y" && used[2] == "z",
          "DATA_CONFIG.POINT_FEATURE_ENCODING.used_feature_list", "must start with x, y, z");
    const auto& src = d.point_feature_encoding.src_feature_list;
    for (const auto& f : used)
        check(std::find(src.begin(), src.end(), f) != src.end(),
              "DATA_CONFIG.POINT_FEATURE_ENCODING.used_feature_list", "'" + f + "' is not in src_feature_list");
}

// DATA_CONFIG.POINT_VALUE_LIMITS (lib/io/point_limits.h): finite, non-empty, a known policy.
void check_point_limits(const DetectorConfig& c, const Checker& check) {
    const PointValueLimitsConfig& l = c.data_config.point_value_limits;
    const char* key = "DATA_CONFIG.POINT_VALUE_LIMITS";
    check(std::isfinite(l.max_abs_xyz) && l.max_abs_xyz > 0, key, "MAX_ABS_XYZ must be a finite number > 0");
    check(l.intensity_range.size() == 2 && std::isfinite(l.intensity_range[0]) && std::isfinite(l.intensity_range[1]) &&
              l.intensity_range[0] <= l.intensity_range[1],
          key, "INTENSITY_RANGE needs 2 finite values, min <= max");
    check(l.on_violation == "error" || l.on_violation == "clip" || l.on_violation == "drop", key,
          "ON_VIOLATION '" + l.on_violation + "' (error, clip or drop)");
}

// Returns the BEV feature stride (voxels) of the 2-D backbone's output.
int check_backbones(const DetectorConfig& c, const Checker& check) {
    const ModelConfig& m = c.model;
    check(m.vfe.name == "MeanVFE", "MODEL.VFE.NAME", "only MeanVFE is implemented");
    check(m.backbone_3d.name == "VoxelBackBone8x", "MODEL.BACKBONE_3D.NAME", "only VoxelBackBone8x is implemented");
    check(m.backbone_3d.num_filters.size() == 5, "MODEL.BACKBONE_3D.NUM_FILTERS", "needs 5 values (conv1..4, out)");
    check(m.map_to_bev.name == "HeightCompression", "MODEL.MAP_TO_BEV.NAME", "only HeightCompression is implemented");
    const DataProcessorConfig& v = voxel_processor(c);
    const auto& r = c.data_config.point_cloud_range;
    const int grid_z = int(std::lround((r[5] - r[2]) / v.voxel_size[2]));
    const int depth = backbone_out_depth(grid_z + 1);
    check(depth >= 1, "DATA_PROCESSOR.VOXEL_SIZE", "grid too low for VoxelBackBone8x");
    check(m.map_to_bev.num_bev_features == m.backbone_3d.num_filters[4] * depth, "MODEL.MAP_TO_BEV.NUM_BEV_FEATURES",
          "must be NUM_FILTERS[4] x output depth = " + std::to_string(m.backbone_3d.num_filters[4]) + " x " +
              std::to_string(depth));
    const BaseBEVBackboneConfig& b = m.backbone_2d;
    check(b.name == "BaseBEVBackbone", "MODEL.BACKBONE_2D.NAME", "only BaseBEVBackbone is implemented");
    const size_t n = b.layer_nums.size();
    check(n >= 1 && b.layer_strides.size() == n && b.num_filters.size() == n, "MODEL.BACKBONE_2D",
          "LAYER_NUMS, LAYER_STRIDES and NUM_FILTERS must have the same length");
    check(b.upsample_strides.size() == n && b.num_upsample_filters.size() == n, "MODEL.BACKBONE_2D",
          "UPSAMPLE_STRIDES and NUM_UPSAMPLE_FILTERS must have one entry per block");
    int stride = 8, bev_stride = -1;
    for (size_t i = 0; i < n; ++i) {
        check(b.layer_strides[i] >= 1 && b.upsample_strides[i] >= 1 && b.layer_nums[i] >= 0,
              "MODEL.BACKBONE_2D", "strides must be >= 1, layer counts >= 0");
        stride *= b.layer_strides[i];
        check(stride % b.upsample_strides[i] == 0, "MODEL.BACKBONE_2D.UPSAMPLE_STRIDES", "does not divide the stride");
        const int s = stride / b.upsample_strides[i];
        check(bev_stride < 0 || s == bev_stride, "MODEL.BACKBONE_2D.UPSAMPLE_STRIDES",
              "deblocks must all reach the same resolution");
        bev_stride = s;
    }
    return bev_stride;
}

void check_head(const DetectorConfig& c, const Checker& check, int bev_stride) {
    const AnchorHeadConfig& h = c.model.dense_head;
    check(h.name == "AnchorHeadSingle", "MODEL.DENSE_HEAD.NAME", "only AnchorHeadSingle is implemented");
    check(h.num_dir_bins >= 1, "MODEL.DENSE_HEAD.NUM_DIR_BINS", "must be >= 1");
    check(h.anchor_generator_config.size() == c.class_names.size(), "MODEL.DENSE_HEAD.ANCHOR_GENERATOR_CONFIG",
          "needs one entry per CLASS_NAMES entry");
    std::set<std::string> seen;
    for (size_t i = 0; i < h.anchor_generator_config.size(); ++i) {
        const AnchorGeneratorConfig& a = h.anchor_generator_config[i];
        const char* key = "MODEL.DENSE_HEAD.ANCHOR_GENERATOR_CONFIG";
        check(a.class_name == c.class_names[i], key, "entry " + std::to_string(i) + " is '" + a.class_name +
                                                          "', CLASS_NAMES says '" + c.class_names[i] + "'");
        check(seen.insert(a.class_name).second, key, "duplicate class " + a.class_name);
        check(!a.anchor_sizes.empty() && !a.anchor_rotations.empty() && !a.anchor_bottom_heights.empty(), key,
              "sizes, rotations and bottom heights must be non-empty");
        for (const auto& s : a.anchor_sizes) check(s.size() == 3, key, "anchor_sizes entries need 3 values");
        check(a.unmatched_threshold <= a.matched_threshold, key, "unmatched_threshold > matched_threshold");
        check(a.feature_map_stride == bev_stride, key,
              "feature_map_stride must equal the BEV stride " + std::to_string(bev_stride));
    }
    const TargetAssignerConfig& t = h.target_assigner_config;
    check(t.name == "AxisAlignedTargetAssigner", "MODEL.DENSE_HEAD.TARGET_ASSIGNER_CONFIG.NAME",
          "only AxisAlignedTargetAssigner is implemented");
    check(t.pos_fraction < 0, "MODEL.DENSE_HEAD.TARGET_ASSIGNER_CONFIG.POS_FRACTION",
          "anchor sampling (POS_FRACTION >= 0) is not implemented; use -1.0");
    check(!t.match_height, "MODEL.DENSE_HEAD.TARGET_ASSIGNER_CONFIG.MATCH_HEIGHT", "True is not implemented");
    check(t.box_coder == "ResidualCoder", "MODEL.DENSE_HEAD.TARGET_ASSIGNER_CONFIG.BOX_CODER",
          "only ResidualCoder is implemented");
    check(h.loss_config.loss_weights.code_weights.size() == 7, "MODEL.DENSE_HEAD.LOSS_CONFIG.LOSS_WEIGHTS.code_weights",
          "needs 7 values");
    const std::string& nms = c.model.post_processing.nms_config.nms_type;
    check(nms == "nms_gpu" || nms == "nms_normal", "MODEL.POST_PROCESSING.NMS_CONFIG.NMS_TYPE",
          "must be nms_gpu or nms_normal");
}

void check_roi_head(const DetectorConfig& c, const Checker& check, int bev_stride) {
    const ModelConfig& m = c.model;
    check(m.name == "SECONDNet" || m.name == "SECONDNetIoU", "MODEL.NAME", "must be SECONDNet or SECONDNetIoU");
    if (m.name == "SECONDNet") {
        check(!m.roi_head, "MODEL.ROI_HEAD", "SECONDNet has no ROI head");
        return;
    }
    check(bool(m.roi_head), "MODEL.ROI_HEAD", "SECONDNetIoU needs a ROI_HEAD section");
    const SecondHeadConfig& r = *m.roi_head;
    check(r.name == "SECONDHead", "MODEL.ROI_HEAD.NAME", "only SECONDHead is implemented");
    int bev_channels = 0;
    for (int f : m.backbone_2d.num_upsample_filters) bev_channels += f;
    check(r.roi_grid_pool.in_channel == bev_channels, "MODEL.ROI_HEAD.ROI_GRID_POOL.IN_CHANNEL",
          "must equal sum(NUM_UPSAMPLE_FILTERS) = " + std::to_string(bev_channels));
    check(r.roi_grid_pool.downsample_ratio == bev_stride, "MODEL.ROI_HEAD.ROI_GRID_POOL.DOWNSAMPLE_RATIO",
          "must equal the BEV stride " + std::to_string(bev_stride));
    check(r.roi_grid_pool.grid_size >= 1, "MODEL.ROI_HEAD.ROI_GRID_POOL.GRID_SIZE", "must be >= 1");
    check(!r.shared_fc.empty() && !r.iou_fc.empty(), "MODEL.ROI_HEAD", "SHARED_FC and IOU_FC must be non-empty");
    check(r.dp_ratio >= 0 && r.dp_ratio < 1, "MODEL.ROI_HEAD.DP_RATIO", "must be in [0, 1)");
    const ProposalTargetConfig& t = r.target_config;
    check(t.cls_score_type == "roi_iou" || t.cls_score_type == "raw_roi_iou",
          "MODEL.ROI_HEAD.TARGET_CONFIG.CLS_SCORE_TYPE", "must be roi_iou or raw_roi_iou");
    check(t.roi_per_image >= 1 && t.fg_ratio >= 0 && t.fg_ratio <= 1, "MODEL.ROI_HEAD.TARGET_CONFIG",
          "ROI_PER_IMAGE >= 1 and FG_RATIO in [0, 1]");
    check(t.cls_bg_thresh_lo <= t.reg_fg_thresh && t.cls_bg_thresh < t.cls_fg_thresh, "MODEL.ROI_HEAD.TARGET_CONFIG",
          "thresholds out of order");
    check(r.loss_config.iou_loss == "BinaryCrossEntropy", "MODEL.ROI_HEAD.LOSS_CONFIG.IOU_LOSS",
          "only BinaryCrossEntropy is implemented");
}

}  // namespace

void validate_config(const DetectorConfig& c) {
    const Checker check{c};
    check(!c.class_names.empty(), "CLASS_NAMES", "must not be empty");
    check_data(c, check);
    check_point_limits(c, check);
    const int bev_stride = check_backbones(c, check);
    check_head(c, check, bev_stride);
    check_roi_head(c, check, bev_stride);
    const OptimizationConfig& o = c.optimization;
    check(o.lr > 0 && o.batch_size_per_gpu >= 1 && o.num_epochs >= 1, "OPTIMIZATION",
          "LR > 0, BATCH_SIZE_PER_GPU >= 1 and NUM_EPOCHS >= 1");
    check(o.moms.size() == 2, "OPTIMIZATION.MOMS", "needs 2 values");
    if (c.lsf) validate_lsf_config(*c.lsf, c.source_file);
}

}  // namespace lsf::det
