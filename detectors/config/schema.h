// The typed schema of an OpenPCDet-style detector config (docs/DEVELOPING.md): one aggregate per YAML
// section, default member initialisers = OpenPCDet's values (tools/cfgs/kitti_models/second.yaml
// with tools/cfgs/dataset_configs/kitti_dataset.yaml; ROI_HEAD = second_iou.yaml), and one visit()
// per struct listing each key once. Reading (config_yaml.h), writing, --set overrides and the
// printed effective config all walk visit(), so a key cannot exist in one and not the others.
// Sections whose keys depend on NAME (augmentors, processors) visit NAME first, then its keys.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "detectors/config/lsf_schema.h"
#include "nn/optim/build.h"

namespace lsf::det {

template <class T> struct TrainTest {  // {'train': ..., 'test': ...}
    T train{};
    T test{};
};
template <class T, class V> void visit(TrainTest<T>& c, V& v) {
    v("train", c.train);
    v("test", c.test);
}

// ---------------- DATA_CONFIG ----------------
struct GtSamplingPrepare {
    std::vector<std::string> filter_by_min_points{"Car:5", "Pedestrian:5", "Cyclist:5"};
    std::vector<int> filter_by_difficulty{-1};
};
template <class V> void visit(GtSamplingPrepare& c, V& v) {
    v("filter_by_min_points", c.filter_by_min_points);
    v("filter_by_difficulty", c.filter_by_difficulty);
}

// One AUG_CONFIG_LIST entry (pcdet/datasets/augmentor/data_augmentor.py); keys depend on NAME.
struct AugmentorConfig {
    std::string name;                                                // NAME (required)
    bool use_road_plane = true;                                      // gt_sampling
    std::vector<std::string> db_info_path{"kitti_dbinfos_train.pkl"};
    GtSamplingPrepare prepare;
    std::vector<std::string> sample_groups{"Car:20", "Pedestrian:15", "Cyclist:15"};
    int num_point_features = 4;
    bool database_with_fakelidar = false;
    std::vector<double> remove_extra_width{0.0, 0.0, 0.0};
    bool limit_whole_scene = true;
    std::vector<std::string> along_axis_list{"x"};                   // random_world_flip
    std::vector<double> world_rot_angle{-0.78539816, 0.78539816};    // random_world_rotation
    std::vector<double> world_scale_range{0.95, 1.05};               // random_world_scaling
    std::vector<double> scale_uniform_noise{0.75, 1.05};             // random_object_scaling (ROS)
    std::vector<double> size_res{-0.16, -0.15, -0.06};               // normalize_object_size (SN)
    double rot_prob = 0.8;                                           // random_object_rotation
    std::vector<double> rot_uniform_noise{-0.78539816, 0.78539816};
    int beam = 64;                       // random_beam_downsample / random_beam_upsample (DTS RBRS)
    std::vector<double> beam_prob;       // per beam (downsample) or beam pair (upsample), BEAM entries
    double phi_threshold = 0.03;         // rad, upsample pairing (read, unused, by the downsample)
    bool filter_gt_boxes = false;        // downsample: drop boxes left with < MIN_POINTS_OF_GT points
    int beam_min_points_of_gt = 1;
    std::string exp_name = "dropout_p02_swap_p02_mix_p02_sparse40_p01_noise10_p01";  // pa_aug (PA-AUG)
};
template <class V> void visit(AugmentorConfig& c, V& v) {
    v("NAME", c.name);
    const std::string& n = c.name;
    if (n.empty()) {
        v.invalid("NAME missing");
    } else if (n == "gt_sampling") {
        v("USE_ROAD_PLANE", c.use_road_plane);       v("DB_INFO_PATH", c.db_info_path);
        v("PREPARE", c.prepare);                     v("SAMPLE_GROUPS", c.sample_groups);
        v("NUM_POINT_FEATURES", c.num_point_features);
        v("DATABASE_WITH_FAKELIDAR", c.database_with_fakelidar);
        v("REMOVE_EXTRA_WIDTH", c.remove_extra_width); v("LIMIT_WHOLE_SCENE", c.limit_whole_scene);
    } else if (n == "random_world_flip") {
        v("ALONG_AXIS_LIST", c.along_axis_list);
    } else if (n == "random_world_rotation") {
        v("WORLD_ROT_ANGLE", c.world_rot_angle);
    } else if (n == "random_world_scaling") {
        v("WORLD_SCALE_RANGE", c.world_scale_range);
    } else if (n == "random_object_scaling") {
        v("SCALE_UNIFORM_NOISE", c.scale_uniform_noise);
    } else if (n == "normalize_object_size") {
        v("SIZE_RES", c.size_res);
    } else if (n == "random_object_rotation") {
        v("ROT_PROB", c.rot_prob);                   v("ROT_UNIFORM_NOISE", c.rot_uniform_noise);
    } else if (n == "random_beam_downsample") {
        v("BEAM", c.beam);                           v("BEAM_PROB", c.beam_prob);
        v("PHI_THRESHOLD", c.phi_threshold);         v("FILTER_GT_BOXES", c.filter_gt_boxes);
        v("MIN_POINTS_OF_GT", c.beam_min_points_of_gt);
    } else if (n == "random_beam_upsample") {
        v("BEAM", c.beam);                           v("BEAM_PROB", c.beam_prob);
        v("PHI_THRESHOLD", c.phi_threshold);
    } else if (n == "pa_aug") {
        v("EXP_NAME", c.exp_name);
    } else {
        v.invalid("unknown augmentor NAME '" + n + "' (known: gt_sampling, random_world_flip, "
                  "random_world_rotation, random_world_scaling, random_object_scaling, "
                  "normalize_object_size, random_object_rotation, random_beam_downsample, "
                  "random_beam_upsample, pa_aug)");
    }
}

inline std::vector<AugmentorConfig> kitti_default_augmentors() {
    AugmentorConfig gt, flip, rot, scale;
    gt.name = "gt_sampling";
    flip.name = "random_world_flip";
    rot.name = "random_world_rotation";
    scale.name = "random_world_scaling";
    return {gt, flip, rot, scale};
}

struct DataAugmentorConfig {
    std::vector<std::string> disable_aug_list{"placeholder"};
    std::vector<AugmentorConfig> aug_config_list = kitti_default_augmentors();
};
template <class V> void visit(DataAugmentorConfig& c, V& v) {
    v("DISABLE_AUG_LIST", c.disable_aug_list);
    v("AUG_CONFIG_LIST", c.aug_config_list);
}

struct PointFeatureEncodingConfig {
    std::string encoding_type = "absolute_coordinates_encoding";
    std::vector<std::string> used_feature_list{"x", "y", "z", "intensity"};
    std::vector<std::string> src_feature_list{"x", "y", "z", "intensity"};
};
template <class V> void visit(PointFeatureEncodingConfig& c, V& v) {
    v("encoding_type", c.encoding_type);
    v("used_feature_list", c.used_feature_list);
    v("src_feature_list", c.src_feature_list);
}

// One DATA_PROCESSOR entry (pcdet/datasets/processor/data_processor.py); keys depend on NAME.
struct DataProcessorConfig {
    std::string name;                                              // NAME (required)
    bool remove_outside_boxes = true;                              // mask_points_and_boxes_outside_range
    TrainTest<bool> shuffle_enabled{true, false};                  // shuffle_points
    std::vector<double> voxel_size{0.05, 0.05, 0.1};               // transform_points_to_voxels
    int max_points_per_voxel = 5;
    TrainTest<int> max_number_of_voxels{16000, 40000};
    std::vector<double> length_range{1.0, 10.0};                   // mask_boxes_outside_length
};
template <class V> void visit(DataProcessorConfig& c, V& v) {
    v("NAME", c.name);
    const std::string& n = c.name;
    if (n.empty()) {
        v.invalid("NAME missing");
    } else if (n == "mask_points_and_boxes_outside_range") {
        v("REMOVE_OUTSIDE_BOXES", c.remove_outside_boxes);
    } else if (n == "shuffle_points") {
        v("SHUFFLE_ENABLED", c.shuffle_enabled);
    } else if (n == "transform_points_to_voxels") {
        v("VOXEL_SIZE", c.voxel_size);
        v("MAX_POINTS_PER_VOXEL", c.max_points_per_voxel);
        v("MAX_NUMBER_OF_VOXELS", c.max_number_of_voxels);
    } else if (n == "mask_boxes_outside_length") {
        v("LENGTH_RANGE", c.length_range);
    } else {
        v.invalid("unknown data processor NAME '" + n + "' (known: mask_boxes_outside_length, "
                  "mask_points_and_boxes_outside_range, shuffle_points, transform_points_to_voxels)");
    }
}

inline std::vector<DataProcessorConfig> kitti_default_processors() {
    DataProcessorConfig mask, shuffle, voxels;
    mask.name = "mask_points_and_boxes_outside_range";
    shuffle.name = "shuffle_points";
    voxels.name = "transform_points_to_voxels";
    return {mask, shuffle, voxels};
}

// lsf3d extension: plausible point values (lib/io/point_limits.h). OpenPCDet has no such check; a
// finite absurd value (intensity 1e30) silently poisons BatchNorm statistics.
struct PointValueLimitsConfig {
    double max_abs_xyz = 1000.0;                      // metres
    std::vector<double> intensity_range{0.0, 1e6};    // [min, max] of the 'intensity' feature
    std::string on_violation = "error";               // error | clip | drop
};
template <class V> void visit(PointValueLimitsConfig& c, V& v) {
    v("MAX_ABS_XYZ", c.max_abs_xyz);
    v("INTENSITY_RANGE", c.intensity_range);
    v("ON_VIOLATION", c.on_violation);
}

// DATA_CONFIG.TEST (ST3D's target-dataset configs): BOX_FILTER.FOV_FILTER drops predictions whose
// centre does not project into the image with a 5-px margin (docs/eval.md, cross-domain protocol).
struct BoxFilterConfig {
    bool fov_filter = false;
};
template <class V> void visit(BoxFilterConfig& c, V& v) { v("FOV_FILTER", c.fov_filter); }
// EVAL_IN_RANGE: the evaluation leaves out ground truth and predictions whose centre, in the model's
// (shifted) LiDAR frame, lies outside POINT_CLOUD_RANGE in x or y (docs/eval.md): for a model whose
// range is smaller than the labelled area, as nuScenes' evaluation keeps cars within 50 m.
struct DatasetTestConfig {
    BoxFilterConfig box_filter;
    bool eval_in_range = false;
};
template <class V> void visit(DatasetTestConfig& c, V& v) {
    v("BOX_FILTER", c.box_filter);
    v("EVAL_IN_RANGE", c.eval_in_range);
}

struct DataConfig {
    std::string dataset = "KittiDataset";
    std::string data_path = "../data/kitti";
    std::string processed_data_tag;                                 // Waymo only
    std::vector<double> point_cloud_range{0, -40, -3, 70.4, 40, 1};
    int min_points_of_gt = 0;                                       // Waymo / DA configs
    TrainTest<std::string> data_split{"train", "val"};
    TrainTest<std::vector<std::string>> info_path{{"kitti_infos_train.pkl"}, {"kitti_infos_val.pkl"}};
    TrainTest<int> sampled_interval{1, 1};                          // Waymo only
    bool info_with_fakelidar = false;
    std::vector<std::string> get_item_list{"points"};
    bool fov_points_only = true;
    DataAugmentorConfig data_augmentor;
    PointFeatureEncodingConfig point_feature_encoding;
    std::vector<DataProcessorConfig> data_processor = kitti_default_processors();
    PointValueLimitsConfig point_value_limits;
    // Cross-domain evaluation (ST3D; docs/eval.md): SHIFT_COOR [dx, dy, dz] is added to points and GT
    // at load and subtracted from predictions ([] = none); EVAL_MODE (lsf3d) kitti = the devkit's
    // difficulties, overall = ST3D's Waymo / nuScenes conversion (dummy 2-D boxes, one value).
    std::vector<double> shift_coor;
    std::string eval_mode = "kitti";
    DatasetTestConfig test;
};
template <class V> void visit(DataConfig& c, V& v) {
    v("DATASET", c.dataset);                         v("DATA_PATH", c.data_path);
    v("PROCESSED_DATA_TAG", c.processed_data_tag);   v("POINT_CLOUD_RANGE", c.point_cloud_range);
    v("MIN_POINTS_OF_GT", c.min_points_of_gt);       v("DATA_SPLIT", c.data_split);
    v("INFO_PATH", c.info_path);                     v("SAMPLED_INTERVAL", c.sampled_interval);
    v("INFO_WITH_FAKELIDAR", c.info_with_fakelidar); v("GET_ITEM_LIST", c.get_item_list);
    v("FOV_POINTS_ONLY", c.fov_points_only);         v("DATA_AUGMENTOR", c.data_augmentor);
    v("POINT_FEATURE_ENCODING", c.point_feature_encoding);
    v("DATA_PROCESSOR", c.data_processor);
    v("POINT_VALUE_LIMITS", c.point_value_limits);
    v("SHIFT_COOR", c.shift_coor);                   v("EVAL_MODE", c.eval_mode);
    v("TEST", c.test);
}

// ---------------- MODEL ----------------
struct NamedConfig {  // a stage with nothing but its NAME (VFE)
    std::string name;
};
template <class V> void visit(NamedConfig& c, V& v) { v("NAME", c.name); }

struct Backbone3dConfig {
    std::string name = "VoxelBackBone8x";
    // lsf3d extension (OpenPCDet hard-codes these): channels of conv1..conv4 and conv_out
    // (conv_input = conv1). Smaller values make the sim/ configs trainable on two cores.
    std::vector<int> num_filters{16, 32, 64, 64, 128};
};
template <class V> void visit(Backbone3dConfig& c, V& v) {
    v("NAME", c.name);
    v("NUM_FILTERS", c.num_filters);
}

struct MapToBevConfig {
    std::string name = "HeightCompression";
    int num_bev_features = 256;
};
template <class V> void visit(MapToBevConfig& c, V& v) {
    v("NAME", c.name);
    v("NUM_BEV_FEATURES", c.num_bev_features);
}

struct BaseBEVBackboneConfig {
    std::string name = "BaseBEVBackbone";
    std::vector<int> layer_nums{5, 5}, layer_strides{1, 2}, num_filters{128, 256};
    std::vector<int> upsample_strides{1, 2}, num_upsample_filters{256, 256};
};
template <class V> void visit(BaseBEVBackboneConfig& c, V& v) {
    v("NAME", c.name);
    v("LAYER_NUMS", c.layer_nums);                   v("LAYER_STRIDES", c.layer_strides);
    v("NUM_FILTERS", c.num_filters);                 v("UPSAMPLE_STRIDES", c.upsample_strides);
    v("NUM_UPSAMPLE_FILTERS", c.num_upsample_filters);
}

struct AnchorGeneratorConfig {  // one ANCHOR_GENERATOR_CONFIG entry (lower-case keys, as OpenPCDet)
    std::string class_name = "Car";
    std::vector<std::vector<double>> anchor_sizes{{3.9, 1.6, 1.56}};
    std::vector<double> anchor_rotations{0, 1.57};
    std::vector<double> anchor_bottom_heights{-1.78};
    bool align_center = false;
    int feature_map_stride = 8;
    double matched_threshold = 0.6;
    double unmatched_threshold = 0.45;
};
template <class V> void visit(AnchorGeneratorConfig& c, V& v) {
    v("class_name", c.class_name);                   v("anchor_sizes", c.anchor_sizes);
    v("anchor_rotations", c.anchor_rotations);       v("anchor_bottom_heights", c.anchor_bottom_heights);
    v("align_center", c.align_center);               v("feature_map_stride", c.feature_map_stride);
    v("matched_threshold", c.matched_threshold);     v("unmatched_threshold", c.unmatched_threshold);
}

inline std::vector<AnchorGeneratorConfig> kitti_default_anchors() {
    AnchorGeneratorConfig car, ped, cyc;
    ped.class_name = "Pedestrian";
    ped.anchor_sizes = {{0.8, 0.6, 1.73}};
    ped.anchor_bottom_heights = {-0.6};
    ped.matched_threshold = 0.5;
    ped.unmatched_threshold = 0.35;
    cyc = ped;
    cyc.class_name = "Cyclist";
    cyc.anchor_sizes = {{1.76, 0.6, 1.73}};
    return {car, ped, cyc};
}

struct TargetAssignerConfig {
    std::string name = "AxisAlignedTargetAssigner";
    double pos_fraction = -1.0;
    int sample_size = 512;
    bool norm_by_num_examples = false;
    bool match_height = false;
    std::string box_coder = "ResidualCoder";
};
template <class V> void visit(TargetAssignerConfig& c, V& v) {
    v("NAME", c.name);                               v("POS_FRACTION", c.pos_fraction);
    v("SAMPLE_SIZE", c.sample_size);                 v("NORM_BY_NUM_EXAMPLES", c.norm_by_num_examples);
    v("MATCH_HEIGHT", c.match_height);               v("BOX_CODER", c.box_coder);
}

struct RpnLossWeights {
    double cls_weight = 1.0, loc_weight = 2.0, dir_weight = 0.2;
    std::vector<double> code_weights{1, 1, 1, 1, 1, 1, 1};
};
template <class V> void visit(RpnLossWeights& c, V& v) {
    v("cls_weight", c.cls_weight);                   v("loc_weight", c.loc_weight);
    v("dir_weight", c.dir_weight);                   v("code_weights", c.code_weights);
}
struct RpnLossConfig {
    RpnLossWeights loss_weights;
};
template <class V> void visit(RpnLossConfig& c, V& v) { v("LOSS_WEIGHTS", c.loss_weights); }

struct AnchorHeadConfig {
    std::string name = "AnchorHeadSingle";
    bool class_agnostic = false;
    bool use_direction_classifier = true;
    double dir_offset = 0.78539, dir_limit_offset = 0.0;
    int num_dir_bins = 2;
    std::vector<AnchorGeneratorConfig> anchor_generator_config = kitti_default_anchors();
    TargetAssignerConfig target_assigner_config;
    RpnLossConfig loss_config;
};
template <class V> void visit(AnchorHeadConfig& c, V& v) {
    v("NAME", c.name);                               v("CLASS_AGNOSTIC", c.class_agnostic);
    v("USE_DIRECTION_CLASSIFIER", c.use_direction_classifier);
    v("DIR_OFFSET", c.dir_offset);                   v("DIR_LIMIT_OFFSET", c.dir_limit_offset);
    v("NUM_DIR_BINS", c.num_dir_bins);               v("ANCHOR_GENERATOR_CONFIG", c.anchor_generator_config);
    v("TARGET_ASSIGNER_CONFIG", c.target_assigner_config);
    v("LOSS_CONFIG", c.loss_config);
}

struct NmsSectionConfig {  // NMS_CONFIG (post-processing defaults)
    bool multi_classes_nms = false;
    std::string nms_type = "nms_gpu";
    double nms_thresh = 0.01;
    int nms_pre_maxsize = 4096, nms_post_maxsize = 500;
};
template <class V> void visit(NmsSectionConfig& c, V& v) {
    v("MULTI_CLASSES_NMS", c.multi_classes_nms);     v("NMS_TYPE", c.nms_type);
    v("NMS_THRESH", c.nms_thresh);                   v("NMS_PRE_MAXSIZE", c.nms_pre_maxsize);
    v("NMS_POST_MAXSIZE", c.nms_post_maxsize);
}

struct ProposalNmsConfig {  // ROI_HEAD.NMS_CONFIG: TRAIN / TEST (docs/detectors.md)
    NmsSectionConfig train{false, "nms_gpu", 0.8, 9000, 512};
    NmsSectionConfig test{false, "nms_gpu", 0.7, 1024, 100};
};
template <class V> void visit(ProposalNmsConfig& c, V& v) {
    v("TRAIN", c.train);
    v("TEST", c.test);
}

// ROI_HEAD.ROI_GRID_POOL. SECONDHead: a BEV grid (GRID_SIZE, IN_CHANNEL, DOWNSAMPLE_RATIO).
// PVRCNNHead: RoI-grid set abstraction over the keypoints (GRID_SIZE, NAME, MLPS, POOL_RADIUS,
// NSAMPLE, POOL_METHOD; pointnet2_stack build_local_aggregation_module). `head` is not a key: the
// ROI_HEAD NAME, which chooses the keys (set by RoiHeadConfig's visit).
struct RoiGridPoolConfig {
    std::string head = "SECONDHead";
    int grid_size = 7, in_channel = 512, downsample_ratio = 8;
    std::string name = "StackSAModuleMSG";
    std::vector<std::vector<int>> mlps{{64, 64}, {64, 64}};
    std::vector<double> pool_radius{0.8, 1.6};
    std::vector<int> nsample{16, 16};
    std::string pool_method = "max_pool";
};
template <class V> void visit(RoiGridPoolConfig& c, V& v) {
    v("GRID_SIZE", c.grid_size);
    if (c.head == "PVRCNNHead") {
        v("NAME", c.name);                           v("MLPS", c.mlps);
        v("POOL_RADIUS", c.pool_radius);             v("NSAMPLE", c.nsample);
        v("POOL_METHOD", c.pool_method);
    } else {
        v("IN_CHANNEL", c.in_channel);               v("DOWNSAMPLE_RATIO", c.downsample_ratio);
    }
}

struct ProposalTargetConfig {  // ROI_HEAD.TARGET_CONFIG (docs/detectors.md)
    std::string box_coder = "ResidualCoder";
    int roi_per_image = 128;
    double fg_ratio = 0.5;
    bool sample_roi_by_each_class = true;
    std::string cls_score_type = "roi_iou";
    double cls_fg_thresh = 0.75, cls_bg_thresh = 0.25, cls_bg_thresh_lo = 0.1;
    double hard_bg_ratio = 0.8, reg_fg_thresh = 0.55;
};
template <class V> void visit(ProposalTargetConfig& c, V& v) {
    v("BOX_CODER", c.box_coder);                     v("ROI_PER_IMAGE", c.roi_per_image);
    v("FG_RATIO", c.fg_ratio);                       v("SAMPLE_ROI_BY_EACH_CLASS", c.sample_roi_by_each_class);
    v("CLS_SCORE_TYPE", c.cls_score_type);           v("CLS_FG_THRESH", c.cls_fg_thresh);
    v("CLS_BG_THRESH", c.cls_bg_thresh);             v("CLS_BG_THRESH_LO", c.cls_bg_thresh_lo);
    v("HARD_BG_RATIO", c.hard_bg_ratio);             v("REG_FG_THRESH", c.reg_fg_thresh);
}

// ROI_HEAD.LOSS_CONFIG; `head` (not a key) is the ROI_HEAD NAME choosing the keys.
struct RoiLossWeights {
    std::string head = "SECONDHead";
    double rcnn_iou_weight = 1.0;                                          // SECONDHead
    double rcnn_cls_weight = 1.0, rcnn_reg_weight = 1.0, rcnn_corner_weight = 1.0;  // PVRCNNHead
    std::vector<double> code_weights{1, 1, 1, 1, 1, 1, 1};
};
template <class V> void visit(RoiLossWeights& c, V& v) {
    if (c.head == "PVRCNNHead") {
        v("rcnn_cls_weight", c.rcnn_cls_weight);     v("rcnn_reg_weight", c.rcnn_reg_weight);
        v("rcnn_corner_weight", c.rcnn_corner_weight);
    } else {
        v("rcnn_iou_weight", c.rcnn_iou_weight);
    }
    v("code_weights", c.code_weights);
}
struct RoiLossConfig {
    std::string head = "SECONDHead";
    std::string iou_loss = "BinaryCrossEntropy";                 // SECONDHead
    std::string cls_loss = "BinaryCrossEntropy", reg_loss = "smooth-l1";  // PVRCNNHead
    bool corner_loss_regularization = true;
    RoiLossWeights loss_weights;
};
template <class V> void visit(RoiLossConfig& c, V& v) {
    c.loss_weights.head = c.head;
    if (c.head == "PVRCNNHead") {
        v("CLS_LOSS", c.cls_loss);                   v("REG_LOSS", c.reg_loss);
        v("CORNER_LOSS_REGULARIZATION", c.corner_loss_regularization);
    } else {
        v("IOU_LOSS", c.iou_loss);
    }
    v("LOSS_WEIGHTS", c.loss_weights);
}

// ROI_HEAD, its keys chosen by NAME: SECONDHead (SECOND-IoU, ST3D second_head.py) or PVRCNNHead
// (pcdet/models/roi_heads/pvrcnn_head.py); detectors/roi_heads/roi_heads.h builds the head by NAME.
struct RoiHeadConfig {
    std::string name = "SECONDHead";
    bool class_agnostic = true;
    std::vector<int> shared_fc{256, 256};
    std::vector<int> iou_fc{256, 256};                   // SECONDHead
    std::vector<int> cls_fc{256, 256}, reg_fc{256, 256}; // PVRCNNHead
    double dp_ratio = 0.3;
    ProposalNmsConfig nms_config;
    RoiGridPoolConfig roi_grid_pool;
    ProposalTargetConfig target_config;
    RoiLossConfig loss_config;
};
template <class V> void visit(RoiHeadConfig& c, V& v) {
    v("NAME", c.name);
    if (c.name != "SECONDHead" && c.name != "PVRCNNHead")
        v.invalid("unknown ROI_HEAD NAME '" + c.name + "' (known: SECONDHead, PVRCNNHead)");
    c.roi_grid_pool.head = c.loss_config.head = c.loss_config.loss_weights.head = c.name;
    v("CLASS_AGNOSTIC", c.class_agnostic);           v("SHARED_FC", c.shared_fc);
    if (c.name == "PVRCNNHead") {
        v("CLS_FC", c.cls_fc);                       v("REG_FC", c.reg_fc);
    } else {
        v("IOU_FC", c.iou_fc);
    }
    v("DP_RATIO", c.dp_ratio);                       v("NMS_CONFIG", c.nms_config);
    v("ROI_GRID_POOL", c.roi_grid_pool);             v("TARGET_CONFIG", c.target_config);
    v("LOSS_CONFIG", c.loss_config);
}

// ---- PV-RCNN's point parts: MODEL.PFE (VoxelSetAbstraction) and MODEL.POINT_HEAD (PointHeadSimple) ----
struct SaSourceConfig {  // one PFE.SA_LAYER entry: a StackSAModuleMSG (pointnet2_stack build_local_aggregation_module)
    int downsample_factor = 1;           // DOWNSAMPLE_FACTOR: voxel stride of an x_conv source
    std::optional<int> input_channels;   // INPUT_CHANNELS; absent: OpenPCDet's rule MLPS[0][0] (x_conv) / C_raw - 3
    std::vector<std::vector<int>> mlps{{16, 16}, {16, 16}};  // per radius, without the input width
    std::vector<double> pool_radius{0.4, 0.8};
    std::vector<int> nsample{16, 16};
};
template <class V> void visit(SaSourceConfig& c, V& v) {
    v("DOWNSAMPLE_FACTOR", c.downsample_factor);     v("INPUT_CHANNELS", c.input_channels);
    v("MLPS", c.mlps);                               v("POOL_RADIUS", c.pool_radius);
    v("NSAMPLE", c.nsample);
}
struct SaLayerConfig {  // PFE.SA_LAYER, one entry per source (tools/cfgs/kitti_models/pv_rcnn.yaml)
    SaSourceConfig raw_points{1, {}, {{16, 16}, {16, 16}}, {0.4, 0.8}, {16, 16}};
    SaSourceConfig x_conv1{1, {}, {{16, 16}, {16, 16}}, {0.4, 0.8}, {16, 16}};
    SaSourceConfig x_conv2{2, {}, {{32, 32}, {32, 32}}, {0.8, 1.2}, {16, 32}};
    SaSourceConfig x_conv3{4, {}, {{64, 64}, {64, 64}}, {1.2, 2.4}, {16, 32}};
    SaSourceConfig x_conv4{8, {}, {{64, 64}, {64, 64}}, {2.4, 4.8}, {16, 32}};
};
template <class V> void visit(SaLayerConfig& c, V& v) {
    v("raw_points", c.raw_points);                   v("x_conv1", c.x_conv1);
    v("x_conv2", c.x_conv2);                         v("x_conv3", c.x_conv3);
    v("x_conv4", c.x_conv4);
}
struct PfeConfig {  // MODEL.PFE (pcdet/models/backbones_3d/pfe/voxel_set_abstraction.py)
    std::string name = "VoxelSetAbstraction";
    std::string point_source = "raw_points";   // raw_points | voxel_centers
    int num_keypoints = 2048;
    int num_output_features = 128;
    std::string sample_method = "FPS";         // SPC is not implemented
    std::vector<std::string> features_source{"bev", "x_conv1", "x_conv2", "x_conv3", "x_conv4", "raw_points"};
    SaLayerConfig sa_layer;
};
template <class V> void visit(PfeConfig& c, V& v) {
    v("NAME", c.name);                               v("POINT_SOURCE", c.point_source);
    v("NUM_KEYPOINTS", c.num_keypoints);             v("NUM_OUTPUT_FEATURES", c.num_output_features);
    v("SAMPLE_METHOD", c.sample_method);             v("FEATURES_SOURCE", c.features_source);
    v("SA_LAYER", c.sa_layer);
}

struct PointHeadTargetConfig {
    std::vector<double> gt_extra_width{0.2, 0.2, 0.2};  // added to (dx, dy, dz): the ignore band
};
template <class V> void visit(PointHeadTargetConfig& c, V& v) { v("GT_EXTRA_WIDTH", c.gt_extra_width); }
struct PointHeadLossWeights {
    double point_cls_weight = 1.0;
};
template <class V> void visit(PointHeadLossWeights& c, V& v) { v("point_cls_weight", c.point_cls_weight); }
struct PointHeadLossConfig {
    std::string loss_reg = "smooth-l1";  // LOSS_REG: read by PointHeadTemplate, unused by PointHeadSimple
    PointHeadLossWeights loss_weights;
};
template <class V> void visit(PointHeadLossConfig& c, V& v) {
    v("LOSS_REG", c.loss_reg);
    v("LOSS_WEIGHTS", c.loss_weights);
}
struct PointHeadConfig {  // MODEL.POINT_HEAD (pcdet/models/dense_heads/point_head_simple.py)
    std::string name = "PointHeadSimple";
    std::vector<int> cls_fc{256, 256};
    bool class_agnostic = true;
    bool use_point_features_before_fusion = true;
    PointHeadTargetConfig target_config;
    PointHeadLossConfig loss_config;
};
template <class V> void visit(PointHeadConfig& c, V& v) {
    v("NAME", c.name);                               v("CLS_FC", c.cls_fc);
    v("CLASS_AGNOSTIC", c.class_agnostic);
    v("USE_POINT_FEATURES_BEFORE_FUSION", c.use_point_features_before_fusion);
    v("TARGET_CONFIG", c.target_config);             v("LOSS_CONFIG", c.loss_config);
}

struct PostProcessingConfig {
    std::vector<double> recall_thresh_list{0.3, 0.5, 0.7};
    double score_thresh = 0.1;
    bool output_raw_score = false;
    std::string eval_metric = "kitti";
    NmsSectionConfig nms_config;
};
template <class V> void visit(PostProcessingConfig& c, V& v) {
    v("RECALL_THRESH_LIST", c.recall_thresh_list);   v("SCORE_THRESH", c.score_thresh);
    v("OUTPUT_RAW_SCORE", c.output_raw_score);       v("EVAL_METRIC", c.eval_metric);
    v("NMS_CONFIG", c.nms_config);
}

struct ModelConfig {
    std::string name = "SECONDNet";
    NamedConfig vfe{"MeanVFE"};
    Backbone3dConfig backbone_3d;
    MapToBevConfig map_to_bev;
    BaseBEVBackboneConfig backbone_2d;
    AnchorHeadConfig dense_head;
    std::optional<RoiHeadConfig> roi_head;  // present for two-stage detectors (NAME chooses the head)
    PostProcessingConfig post_processing;
    std::optional<PfeConfig> pfe;               // PV-RCNN: VoxelSetAbstraction
    std::optional<PointHeadConfig> point_head;  // PV-RCNN: PointHeadSimple
};
template <class V> void visit(ModelConfig& c, V& v) {
    v("NAME", c.name);                               v("VFE", c.vfe);
    v("BACKBONE_3D", c.backbone_3d);                 v("MAP_TO_BEV", c.map_to_bev);
    v("PFE", c.pfe);
    v("BACKBONE_2D", c.backbone_2d);                 v("DENSE_HEAD", c.dense_head);
    v("POINT_HEAD", c.point_head);
    v("ROI_HEAD", c.roi_head);                       v("POST_PROCESSING", c.post_processing);
}

// ---------------- OPTIMIZATION (adam_onecycle, docs/detectors.md) ----------------
// The struct and its visit() are nn's (nn/optim/build.h), so build_optimizer reads it directly.
using OptimizationConfig = nn::OptimizationConfig;

}  // namespace lsf::det
#include "detectors/config/st3d_schema.h"  // DATA_CONFIG_TAR, SELF_TRAIN (ST3D): needs DataConfig
namespace lsf::det {

// ---------------- the whole file ----------------
struct DetectorConfig {
    std::vector<std::string> class_names{"Car", "Pedestrian", "Cyclist"};
    DataConfig data_config;
    ModelConfig model;
    OptimizationConfig optimization;
    std::optional<LsfConfig> lsf;  // LSF: present in LSF training configs (lsf_schema.h)
    std::optional<TargetDataConfig> data_config_tar;  // ST3D self-training (st3d_schema.h)
    std::optional<SelfTrainConfig> self_train;
    // Not YAML keys: derived from the file path (pcdet/config.py, train.py).
    std::string tag;              // TAG: file stem ("second")
    std::string exp_group_path;   // EXP_GROUP_PATH: folder below cfgs/ ("kitti_models")
    std::string source_file;      // the file it was loaded from
    std::vector<std::pair<std::string, std::string>> overrides;  // --set KEY VALUE applied, in order
};
template <class V> void visit(DetectorConfig& c, V& v) {
    v("CLASS_NAMES", c.class_names);
    v("DATA_CONFIG", c.data_config);
    v("MODEL", c.model);
    v("OPTIMIZATION", c.optimization);
    v("LSF", c.lsf);
    v("DATA_CONFIG_TAR", c.data_config_tar);
    v("SELF_TRAIN", c.self_train);
}

}  // namespace lsf::det
