// validate_config: the cross-key checks a model builder relies on (known module NAMEs, list
// lengths, one anchor config per class, the BEV stride the anchors and ROI pooling assume, the
// HeightCompression channel count implied by the grid height) and the grid geometry (the voxel size
// divides the range, the BEV map fits in memory, every BEV level reaches the anchors' map size).
// Mirrors the asserts scattered through OpenPCDet's module constructors, gathered in one place with
// readable messages; the arithmetic is grid_info.h's and VoxelBackBone8x's own.
#include <algorithm>
#include <cmath>
#include <set>

#include "detectors/backbones_3d/spconv_backbone.h"
#include "detectors/config/config.h"
#include "detectors/config/grid_info.h"
#include "lib/core/check.h"

namespace lsf::det {
namespace {

struct Checker {
    const DetectorConfig& c;
    void operator()(bool ok, const char* key, const std::string& msg) const {
        if (!ok) throw Error(config_origin(c, key) + ": " + key + ": " + msg);
    }
};

// The largest HeightCompression map (NUM_BEV_FEATURES x H x W f32) a config may ask for, per frame.
// KITTI's is 36 MB (256 x 200 x 176); the 2-D backbone keeps tens of maps this size for the backward.
constexpr double kMaxBevMapBytes = double(int64_t(2) << 30);

void check_data(const DetectorConfig& c, const Checker& check) {
    const DataConfig& d = c.data_config;
    check(d.point_cloud_range.size() == 6, "DATA_CONFIG.POINT_CLOUD_RANGE", "needs 6 values");
    for (int i = 0; i < 3; ++i)
        check(d.point_cloud_range[i] < d.point_cloud_range[i + 3], "DATA_CONFIG.POINT_CLOUD_RANGE", "min >= max");
    check(d.shift_coor.empty() || d.shift_coor.size() == 3, "DATA_CONFIG.SHIFT_COOR", "needs 3 values [dx, dy, dz] or []");
    for (double s : d.shift_coor)
        check(std::isfinite(s) && std::fabs(s) <= 100, "DATA_CONFIG.SHIFT_COOR", "values must be finite, |v| <= 100 m");
    check(d.eval_mode == "kitti" || d.eval_mode == "overall", "DATA_CONFIG.EVAL_MODE",
          "'" + d.eval_mode + "' (known: kitti, overall)");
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

void check_backbones(const DetectorConfig& c, const Checker& check) {
    const ModelConfig& m = c.model;
    check(m.vfe.name == "MeanVFE", "MODEL.VFE.NAME", "only MeanVFE is implemented");
    check(m.backbone_3d.name == "VoxelBackBone8x", "MODEL.BACKBONE_3D.NAME", "only VoxelBackBone8x is implemented");
    check(m.backbone_3d.num_filters.size() == 5, "MODEL.BACKBONE_3D.NUM_FILTERS", "needs 5 values (conv1..4, out)");
    check(m.map_to_bev.name == "HeightCompression", "MODEL.MAP_TO_BEV.NAME", "only HeightCompression is implemented");
    check(m.map_to_bev.num_bev_features >= 1, "MODEL.MAP_TO_BEV.NUM_BEV_FEATURES", "must be >= 1");
    const BaseBEVBackboneConfig& b = m.backbone_2d;
    check(b.name == "BaseBEVBackbone", "MODEL.BACKBONE_2D.NAME", "only BaseBEVBackbone is implemented");
    const size_t n = b.layer_nums.size();
    check(n >= 1 && b.layer_strides.size() == n && b.num_filters.size() == n, "MODEL.BACKBONE_2D",
          "LAYER_NUMS, LAYER_STRIDES and NUM_FILTERS must have the same length");
    check(b.upsample_strides.size() == n && b.num_upsample_filters.size() == n, "MODEL.BACKBONE_2D",
          "UPSAMPLE_STRIDES and NUM_UPSAMPLE_FILTERS must have one entry per block");
    for (size_t i = 0; i < n; ++i) check(b.layer_nums[i] >= 0, "MODEL.BACKBONE_2D.LAYER_NUMS", "must be >= 0");
    std::string why;
    check(bev_backbone_factor(b, &why) > 0, "MODEL.BACKBONE_2D.LAYER_STRIDES, UPSAMPLE_STRIDES", why);
}

// The voxel size divides the range on every axis (grid = round((max - min) / voxel), as OpenPCDet,
// is then exact) and the BEV map it implies fits kMaxBevMapBytes; both before any grid is built.
void check_grid_size(const DetectorConfig& c, const Checker& check) {
    const std::vector<double>& r = c.data_config.point_cloud_range;
    const std::vector<double>& v = voxel_processor(c).voxel_size;
    const std::array<double, 3> q = sparse::grid_cells_exact({r[0], r[1], r[2], r[3], r[4], r[5]}, {v[0], v[1], v[2]});
    const char* keys = "DATA_CONFIG.POINT_CLOUD_RANGE, DATA_PROCESSOR.VOXEL_SIZE";
    const char* axis = "xyz";
    for (int a = 0; a < 3; ++a)
        check(std::abs(q[size_t(a)] - std::round(q[size_t(a)])) <= 1e-6 + 1e-9 * q[size_t(a)], keys,  // f64 noise
              strprintf("%c: the range %g .. %g (%g m) is %.6g voxels of %g m; VOXEL_SIZE must divide the range "
                        "(OpenPCDet would round the grid to %.0f voxels)",
                        axis[a], r[size_t(a)], r[size_t(a) + 3], r[size_t(a) + 3] - r[size_t(a)], q[size_t(a)],
                        v[size_t(a)], std::round(q[size_t(a)])));
    const double s = VoxelBackBone8x::stride()[2], C = c.model.map_to_bev.num_bev_features;
    const double w = std::ceil(std::round(q[0]) / s), h = std::ceil(std::round(q[1]) / s), bytes = 4 * C * w * h;
    check(bytes <= kMaxBevMapBytes && std::round(q[0]) < 2147483647.0 && std::round(q[1]) < 2147483647.0 &&
              std::round(q[2]) < 2147483647.0, keys,
          strprintf("grid %.0f x %.0f x %.0f cells, BEV map %.0f x %.0f x %.0f features needs ~%.3g GB per frame "
                    "(at most %.0f GB); use a larger VOXEL_SIZE or a smaller POINT_CLOUD_RANGE",
                    std::round(q[0]), std::round(q[1]), std::round(q[2]), w, h, C, bytes / 1e9, kMaxBevMapBytes / 1e9));
}

// The grid through the backbones: VoxelBackBone8x's output depth gives NUM_BEV_FEATURES, and every
// deblock's map must be the anchors' map grid / BEV stride (the deblocks are concatenated). Returns
// the config's GridInfo.
sparse::GridInfo check_grid_levels(const DetectorConfig& c, const Checker& check) {
    const sparse::GridInfo g = grid_info(c);
    const ModelConfig& m = c.model;
    sparse::Int3 out{};
    try {
        out = VoxelBackBone8x::output_shape(g.sparse_shape());
    } catch (const Error& e) {
        check(false, "DATA_PROCESSOR.VOXEL_SIZE",
              "grid too low for VoxelBackBone8x (" + std::to_string(g.grid_size[2]) + " voxels in z): " + e.what());
    }
    check(m.map_to_bev.num_bev_features == m.backbone_3d.num_filters[4] * out[0], "MODEL.MAP_TO_BEV.NUM_BEV_FEATURES",
          "must be NUM_FILTERS[4] x output depth = " + std::to_string(m.backbone_3d.num_filters[4]) + " x " +
              std::to_string(out[0]));
    const std::vector<std::array<int64_t, 2>> sizes = bev_deblock_sizes(m.backbone_2d, out[2], out[1]);
    int64_t multiple = VoxelBackBone8x::stride()[2];
    for (int s : m.backbone_2d.layer_strides) multiple *= s;
    for (size_t i = 0; i < sizes.size(); ++i)
        check(sizes[i][0] == g.bev_size[0] && sizes[i][1] == g.bev_size[1],
              "DATA_CONFIG.POINT_CLOUD_RANGE, DATA_PROCESSOR.VOXEL_SIZE, MODEL.BACKBONE_2D.LAYER_STRIDES",
              strprintf("grid %d x %d voxels: VoxelBackBone8x gives a %d x %d BEV map, BACKBONE_2D deblock %zu gives "
                        "%lld x %lld, the anchors and ROI pooling use grid / %d = %d x %d; the grid x and y must be "
                        "multiples of %lld (%d x the LAYER_STRIDES product)",
                        g.grid_size[0], g.grid_size[1], out[2], out[1], i, (long long)sizes[i][0],
                        (long long)sizes[i][1], g.bev_stride, g.bev_size[0], g.bev_size[1], (long long)multiple,
                        VoxelBackBone8x::stride()[2]));
    return g;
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

void check_pvrcnn_head(const RoiHeadConfig& r, const Checker& check) {
    const RoiGridPoolConfig& p = r.roi_grid_pool;
    check(p.grid_size >= 1, "MODEL.ROI_HEAD.ROI_GRID_POOL.GRID_SIZE", "must be >= 1");
    check(p.name == "StackSAModuleMSG", "MODEL.ROI_HEAD.ROI_GRID_POOL.NAME", "only StackSAModuleMSG is implemented");
    check(p.pool_method == "max_pool", "MODEL.ROI_HEAD.ROI_GRID_POOL.POOL_METHOD", "only max_pool is implemented");
    check(!p.mlps.empty() && p.mlps.size() == p.pool_radius.size() && p.mlps.size() == p.nsample.size(),
          "MODEL.ROI_HEAD.ROI_GRID_POOL", "MLPS, POOL_RADIUS and NSAMPLE need one entry per radius");
    for (size_t k = 0; k < p.mlps.size(); ++k) {
        check(!p.mlps[k].empty() && *std::min_element(p.mlps[k].begin(), p.mlps[k].end()) >= 1,
              "MODEL.ROI_HEAD.ROI_GRID_POOL.MLPS", "every radius needs layers of >= 1 channel");
        check(p.pool_radius[k] > 0 && p.nsample[k] >= 1, "MODEL.ROI_HEAD.ROI_GRID_POOL",
              "POOL_RADIUS > 0 and NSAMPLE >= 1");
    }
    check(!r.cls_fc.empty() && !r.reg_fc.empty(), "MODEL.ROI_HEAD", "CLS_FC and REG_FC must be non-empty");
    check(r.class_agnostic, "MODEL.ROI_HEAD.CLASS_AGNOSTIC", "False is not implemented");
    const RoiLossConfig& l = r.loss_config;
    check(l.cls_loss == "BinaryCrossEntropy", "MODEL.ROI_HEAD.LOSS_CONFIG.CLS_LOSS", "only BinaryCrossEntropy is implemented");
    check(l.reg_loss == "smooth-l1", "MODEL.ROI_HEAD.LOSS_CONFIG.REG_LOSS", "only smooth-l1 is implemented");
    check(l.loss_weights.code_weights.size() == 7, "MODEL.ROI_HEAD.LOSS_CONFIG.LOSS_WEIGHTS.code_weights", "needs 7 values");
}

void check_roi_head(const DetectorConfig& c, const Checker& check, int bev_stride) {
    const ModelConfig& m = c.model;
    check(m.name == "SECONDNet" || m.name == "SECONDNetIoU" || m.name == "PVRCNN", "MODEL.NAME",
          "must be SECONDNet, SECONDNetIoU or PVRCNN");
    if (m.name == "SECONDNet") {
        check(!m.roi_head, "MODEL.ROI_HEAD", "SECONDNet has no ROI head");
        return;
    }
    check(bool(m.roi_head), "MODEL.ROI_HEAD", m.name + " needs a ROI_HEAD section");
    const RoiHeadConfig& r = *m.roi_head;
    const std::string head = m.name == "PVRCNN" ? "PVRCNNHead" : "SECONDHead";
    check(r.name == head, "MODEL.ROI_HEAD.NAME", m.name + " needs " + head);
    check(!r.shared_fc.empty(), "MODEL.ROI_HEAD.SHARED_FC", "must be non-empty");
    check(r.dp_ratio >= 0 && r.dp_ratio < 1, "MODEL.ROI_HEAD.DP_RATIO", "must be in [0, 1)");
    const ProposalTargetConfig& t = r.target_config;
    check(t.cls_score_type == "roi_iou" || t.cls_score_type == "raw_roi_iou",
          "MODEL.ROI_HEAD.TARGET_CONFIG.CLS_SCORE_TYPE", "must be roi_iou or raw_roi_iou");
    check(t.roi_per_image >= 1 && t.fg_ratio >= 0 && t.fg_ratio <= 1, "MODEL.ROI_HEAD.TARGET_CONFIG",
          "ROI_PER_IMAGE >= 1 and FG_RATIO in [0, 1]");
    check(t.cls_bg_thresh_lo <= t.reg_fg_thresh && t.cls_bg_thresh < t.cls_fg_thresh, "MODEL.ROI_HEAD.TARGET_CONFIG",
          "thresholds out of order");
    if (r.name == "PVRCNNHead") {
        check_pvrcnn_head(r, check);
        return;
    }
    int bev_channels = 0;
    for (int f : m.backbone_2d.num_upsample_filters) bev_channels += f;
    check(r.roi_grid_pool.in_channel == bev_channels, "MODEL.ROI_HEAD.ROI_GRID_POOL.IN_CHANNEL",
          "must equal sum(NUM_UPSAMPLE_FILTERS) = " + std::to_string(bev_channels));
    check(r.roi_grid_pool.downsample_ratio == bev_stride, "MODEL.ROI_HEAD.ROI_GRID_POOL.DOWNSAMPLE_RATIO",
          "must equal the BEV stride " + std::to_string(bev_stride));
    check(r.roi_grid_pool.grid_size >= 1, "MODEL.ROI_HEAD.ROI_GRID_POOL.GRID_SIZE", "must be >= 1");
    check(!r.iou_fc.empty(), "MODEL.ROI_HEAD.IOU_FC", "must be non-empty");
    check(r.loss_config.iou_loss == "BinaryCrossEntropy", "MODEL.ROI_HEAD.LOSS_CONFIG.IOU_LOSS",
          "only BinaryCrossEntropy is implemented");
}

// MODEL.PFE and MODEL.POINT_HEAD (PV-RCNN): the implemented NAMEs and methods, known feature
// sources, and SA layers whose lists agree (VoxelSetAbstraction checks the channels it is given).
void check_point_parts(const DetectorConfig& c, const Checker& check) {
    const bool pv = c.model.name == "PVRCNN";
    check(pv == bool(c.model.pfe), "MODEL.PFE", pv ? "PVRCNN needs a PFE section" : "only PVRCNN has a PFE");
    check(pv == bool(c.model.point_head), "MODEL.POINT_HEAD",
          pv ? "PVRCNN needs a POINT_HEAD section" : "only PVRCNN has a POINT_HEAD");
    if (const auto& p = c.model.pfe) {
        check(p->name == "VoxelSetAbstraction", "MODEL.PFE.NAME", "only VoxelSetAbstraction is implemented");
        check(p->point_source == "raw_points" || p->point_source == "voxel_centers", "MODEL.PFE.POINT_SOURCE",
              "must be raw_points or voxel_centers");
        check(p->sample_method == "FPS", "MODEL.PFE.SAMPLE_METHOD", "only FPS is implemented (not SPC)");
        check(p->num_keypoints >= 1 && p->num_output_features >= 1, "MODEL.PFE",
              "NUM_KEYPOINTS and NUM_OUTPUT_FEATURES must be >= 1");
        check(!p->features_source.empty(), "MODEL.PFE.FEATURES_SOURCE", "must not be empty");
        std::set<std::string> seen;
        for (const std::string& s : p->features_source) {
            const bool known = s == "bev" || s == "raw_points" || s == "x_conv1" || s == "x_conv2" || s == "x_conv3" ||
                               s == "x_conv4";
            check(known, "MODEL.PFE.FEATURES_SOURCE",
                  "unknown source '" + s + "' (bev, raw_points, x_conv1, x_conv2, x_conv3, x_conv4)");
            check(seen.insert(s).second, "MODEL.PFE.FEATURES_SOURCE", "'" + s + "' is listed twice");
        }
        const SaLayerConfig& l = p->sa_layer;
        const std::pair<const char*, const SaSourceConfig*> layers[] = {{"MODEL.PFE.SA_LAYER.raw_points", &l.raw_points},
            {"MODEL.PFE.SA_LAYER.x_conv1", &l.x_conv1}, {"MODEL.PFE.SA_LAYER.x_conv2", &l.x_conv2},
            {"MODEL.PFE.SA_LAYER.x_conv3", &l.x_conv3}, {"MODEL.PFE.SA_LAYER.x_conv4", &l.x_conv4}};
        for (const auto& [key, sa] : layers) {
            check(!sa->mlps.empty() && sa->mlps.size() == sa->pool_radius.size() && sa->mlps.size() == sa->nsample.size(),
                  key, "MLPS, POOL_RADIUS and NSAMPLE need one entry per radius");
            for (size_t k = 0; k < sa->mlps.size(); ++k) {
                check(!sa->mlps[k].empty(), key, "an MLPS entry is empty");
                for (int w : sa->mlps[k]) check(w >= 1, key, "MLPS widths must be >= 1");
                check(sa->pool_radius[k] > 0 && sa->nsample[k] >= 1, key, "POOL_RADIUS > 0 and NSAMPLE >= 1");
            }
            check(sa->downsample_factor >= 1, key, "DOWNSAMPLE_FACTOR must be >= 1");
            check(!sa->input_channels || *sa->input_channels >= 0, key, "INPUT_CHANNELS must be >= 0");
        }
    }
    if (const auto& h = c.model.point_head) {
        check(h->name == "PointHeadSimple", "MODEL.POINT_HEAD.NAME", "only PointHeadSimple is implemented");
        check(bool(c.model.pfe), "MODEL.POINT_HEAD", "needs a MODEL.PFE section (its input are the keypoints)");
        for (int w : h->cls_fc) check(w >= 1, "MODEL.POINT_HEAD.CLS_FC", "widths must be >= 1");
        check(h->target_config.gt_extra_width.size() == 3, "MODEL.POINT_HEAD.TARGET_CONFIG.GT_EXTRA_WIDTH",
              "needs 3 values");
    }
}

}  // namespace

void validate_config(const DetectorConfig& c) {
    const Checker check{c};
    check(!c.class_names.empty(), "CLASS_NAMES", "must not be empty");
    check_data(c, check);
    check_point_limits(c, check);
    check_backbones(c, check);
    check_grid_size(c, check);
    const int bev_stride = check_grid_levels(c, check).bev_stride;
    check_head(c, check, bev_stride);
    check_roi_head(c, check, bev_stride);
    check_point_parts(c, check);
    const OptimizationConfig& o = c.optimization;
    check(o.lr > 0 && o.batch_size_per_gpu >= 1 && o.num_epochs >= 1, "OPTIMIZATION",
          "LR > 0, BATCH_SIZE_PER_GPU >= 1 and NUM_EPOCHS >= 1");
    check(o.moms.size() == 2, "OPTIMIZATION.MOMS", "needs 2 values");
    check(o.precision == "f32" || o.precision == "bf16", "OPTIMIZATION.PRECISION",
          "must be f32 or bf16, got '" + o.precision + "'");
    if (c.lsf) validate_lsf_config(*c.lsf, c.source_file);
    validate_self_train_config(c);
    validate_dts_config(c);
}

}  // namespace lsf::det
