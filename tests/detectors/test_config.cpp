// Tests of the config system (detectors/config): every shipped file under data/cfgs loads and
// validates; the schema defaults equal OpenPCDet's second.yaml; `_BASE_CONFIG_` merge semantics;
// unknown keys / type mismatches / duplicate keys name the file, line and key; --set overrides
// (and errors they cause name them); YAML round trip; the grid geometry (voxel size divides the
// range, enormous grids, BEV strides) and GridInfo.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "detectors/config/config.h"
#include "detectors/config/grid_info.h"
#include "detectors/second_net.h"
#include "lib/core/check.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::det;

namespace {

const std::string kData = std::string(LSF_SOURCE_DIR) + "/data";
std::string cfg_path(const std::string& rel) { return kData + "/cfgs/" + rel; }

using lsf::test::error_of;

DetectorConfig from_text(const std::string& text) {
    ConfigLoadOptions o;
    o.data_dir = kData;
    return load_config_string(text, "test.yaml", o);
}

}  // namespace

TEST(Config, EveryShippedModelConfigLoadsAndValidates) {
    int n = 0;
    for (const auto& e : std::filesystem::recursive_directory_iterator(kData + "/cfgs")) {
        const std::string p = e.path().string();
        if (e.path().extension() != ".yaml" || p.find("/dataset_") != std::string::npos) continue;
        SCOPED_TRACE(p);
        DetectorConfig c = load_config(p);
        EXPECT_NO_THROW(validate_config(c));
        EXPECT_EQ(config_to_yaml(load_config_string(config_to_yaml(c), p)), config_to_yaml(c));  // round trip
        ++n;
    }
    EXPECT_GE(n, 8);  // kitti_models x2, kitti x2, waymo, sim x3
}

TEST(Config, SchemaDefaultsAreOpenPCDetSecond) {
    DetectorConfig file = load_config(cfg_path("kitti_models/second.yaml"));
    EXPECT_EQ(config_to_yaml(file), config_to_yaml(DetectorConfig{}));
    EXPECT_EQ(file.tag, "second");
    EXPECT_EQ(file.exp_group_path, "kitti_models");
}

TEST(Config, IssuePathsAreThePublishedFiles) {
    for (const char* name : {"second", "second_iou"}) {
        DetectorConfig a = load_config(cfg_path(std::string("kitti/") + name + ".yaml"));
        DetectorConfig b = load_config(cfg_path(std::string("kitti_models/") + name + ".yaml"));
        EXPECT_EQ(config_to_yaml(a), config_to_yaml(b));
        EXPECT_EQ(a.tag, name);
        EXPECT_EQ(a.exp_group_path, "kitti");
        EXPECT_EQ(config_output_dir(a, "output", "run1"), std::string("output/kitti/") + name + "/run1");
    }
}

TEST(Config, SecondIouValues) {
    DetectorConfig c = load_config(cfg_path("kitti_models/second_iou.yaml"));
    EXPECT_EQ(c.model.name, "SECONDNetIoU");
    ASSERT_TRUE(c.model.roi_head.has_value());
    const RoiHeadConfig& r = *c.model.roi_head;
    EXPECT_EQ(r.target_config.roi_per_image, 128);
    EXPECT_EQ(r.target_config.cls_score_type, "roi_iou");
    EXPECT_DOUBLE_EQ(r.nms_config.train.nms_thresh, 0.8);
    EXPECT_EQ(r.nms_config.train.nms_pre_maxsize, 9000);
    EXPECT_EQ(r.nms_config.test.nms_post_maxsize, 100);
    EXPECT_EQ(r.roi_grid_pool.grid_size, 7);
    EXPECT_EQ(r.roi_grid_pool.in_channel, 512);
    EXPECT_DOUBLE_EQ(r.dp_ratio, 0.3);
    EXPECT_DOUBLE_EQ(c.optimization.lr_clip, 1e-7);
    // DATA_CONFIG came from the base file
    EXPECT_EQ(c.data_config.data_augmentor.aug_config_list.size(), 4u);
    EXPECT_EQ(c.data_config.data_augmentor.aug_config_list[0].name, "gt_sampling");
    EXPECT_TRUE(c.data_config.data_augmentor.aug_config_list[0].use_road_plane);
    EXPECT_EQ(voxel_processor(c).max_number_of_voxels.test, 40000);
}

TEST(Config, WaymoSecondIou) {
    DetectorConfig c = load_config(cfg_path("waymo/second_iou.yaml"));
    EXPECT_EQ(c.class_names, std::vector<std::string>{"Vehicle"});
    EXPECT_EQ(c.data_config.point_cloud_range, (std::vector<double>{-75.2, -75.2, -2, 75.2, 75.2, 4}));
    EXPECT_EQ(voxel_processor(c).voxel_size, (std::vector<double>{0.1, 0.1, 0.15}));
    EXPECT_EQ(voxel_processor(c).max_number_of_voxels.train, 80000);
    ASSERT_EQ(c.data_config.data_processor.size(), 4u);
    EXPECT_EQ(c.data_config.data_processor[0].name, "mask_boxes_outside_length");
    EXPECT_TRUE(c.data_config.data_processor[2].shuffle_enabled.test);
    EXPECT_EQ(c.data_config.processed_data_tag, "waymo_processed_data");  // file overrides the base
    EXPECT_FALSE(c.data_config.info_with_fakelidar);
    EXPECT_EQ(c.data_config.min_points_of_gt, 1);                         // from the base
    EXPECT_EQ(c.data_config.point_feature_encoding.used_feature_list.size(), 3u);
    const auto& a = c.model.dense_head.anchor_generator_config.at(0);
    EXPECT_EQ(a.anchor_sizes, (std::vector<std::vector<double>>{{4.7, 2.1, 1.7}}));
    EXPECT_DOUBLE_EQ(a.matched_threshold, 0.55);
    EXPECT_EQ(c.model.roi_head->target_config.cls_score_type, "raw_roi_iou");
    EXPECT_DOUBLE_EQ(c.optimization.lr, 0.0015);
    EXPECT_EQ(c.optimization.num_epochs, 30);
}

TEST(Config, SimConfigsAreSmall) {
    DetectorConfig c = load_config(cfg_path("sim/second_iou.yaml"));
    EXPECT_EQ(c.model.backbone_3d.num_filters, (std::vector<int>{8, 16, 32, 32, 64}));
    EXPECT_EQ(c.model.backbone_2d.layer_nums, (std::vector<int>{3, 3}));
    EXPECT_TRUE(c.data_config.fov_points_only);  // simulated kitti-like labels exist only in the camera FOV
    ASSERT_EQ(c.data_config.data_augmentor.aug_config_list.size(), 4u);  // list replaced (KITTI's has 4 too)
    EXPECT_EQ(c.data_config.data_augmentor.aug_config_list[0].name, "gt_sampling");
    EXPECT_EQ(c.data_config.data_augmentor.aug_config_list[0].sample_groups[0], "Car:15");  // KITTI: Car:20
    EXPECT_EQ(c.model.roi_head->nms_config.train.nms_post_maxsize, 256);
    EXPECT_DOUBLE_EQ(c.model.roi_head->nms_config.train.nms_thresh, 0.8);  // merged, not replaced
    DetectorConfig s = load_config(cfg_path("sim/second.yaml"));
    EXPECT_EQ(s.model.name, "SECONDNet");
    EXPECT_FALSE(s.model.roi_head.has_value());
    EXPECT_EQ(config_to_yaml(s).find("ROI_HEAD"), std::string::npos);
}

TEST(Config, BaseMergesMappingsAndReplacesLists) {
    DetectorConfig c = from_text(
        "DATA_CONFIG:\n"
        "    _BASE_CONFIG_: cfgs/dataset_configs/kitti_dataset.yaml\n"
        "    POINT_CLOUD_RANGE: [0, -20, -3, 40, 20, 1]\n"
        "    DATA_AUGMENTOR:\n"
        "        DISABLE_AUG_LIST: ['gt_sampling']\n"
        "    DATA_SPLIT: {'train': trainval}\n");
    EXPECT_EQ(c.data_config.point_cloud_range, (std::vector<double>{0, -20, -3, 40, 20, 1}));
    EXPECT_EQ(c.data_config.data_augmentor.disable_aug_list, std::vector<std::string>{"gt_sampling"});
    EXPECT_EQ(c.data_config.data_augmentor.aug_config_list.size(), 4u);  // sibling key kept (merge)
    EXPECT_EQ(c.data_config.data_split.train, "trainval");
    EXPECT_EQ(c.data_config.data_split.test, "val");  // from the base
}

TEST(Config, UnknownKeysNameFileLineAndPath) {
    std::string e = error_of([] { from_text("MODEL:\n    NAME: SECONDNet\n    BOGUS_KEY: 1\n"); });
    EXPECT_NE(e.find("test.yaml:3"), std::string::npos) << e;
    EXPECT_NE(e.find("MODEL.BOGUS_KEY"), std::string::npos) << e;
    EXPECT_NE(e.find("unknown key"), std::string::npos) << e;
    e = error_of([] { from_text("TOP_LEVEL_TYPO: 1\n"); });
    EXPECT_NE(e.find("TOP_LEVEL_TYPO"), std::string::npos) << e;
    // inside a list of flow maps
    e = error_of([] { from_text("MODEL:\n  DENSE_HEAD:\n    ANCHOR_GENERATOR_CONFIG: [{'class_name': 'Car', 'anchr': 1}]\n"); });
    EXPECT_NE(e.find("MODEL.DENSE_HEAD.ANCHOR_GENERATOR_CONFIG.0.anchr"), std::string::npos) << e;
    // augmentor keys depend on NAME: WORLD_ROT_ANGLE is not a random_world_flip key
    e = error_of([] { from_text("DATA_CONFIG:\n  DATA_AUGMENTOR:\n    AUG_CONFIG_LIST:\n"
                                "      - NAME: random_world_flip\n        WORLD_ROT_ANGLE: [0, 1]\n"); });
    EXPECT_NE(e.find("AUG_CONFIG_LIST.0.WORLD_ROT_ANGLE"), std::string::npos) << e;
    e = error_of([] { from_text("DATA_CONFIG:\n  DATA_PROCESSOR:\n    - NAME: voxelize_it\n"); });
    EXPECT_NE(e.find("unknown data processor NAME 'voxelize_it'"), std::string::npos) << e;
    e = error_of([] { from_text("DATA_CONFIG:\n  DATA_PROCESSOR:\n    - VOXEL_SIZE: [1, 1, 1]\n"); });
    EXPECT_NE(e.find("NAME missing"), std::string::npos) << e;
}

TEST(Config, TypeMismatchesAreErrors) {
    struct Case { const char* yaml; const char* key; };
    const Case cases[] = {
        {"OPTIMIZATION:\n  LR: fast\n", "OPTIMIZATION.LR"},
        {"OPTIMIZATION:\n  NUM_EPOCHS: 2.5\n", "OPTIMIZATION.NUM_EPOCHS"},
        {"OPTIMIZATION:\n  NUM_EPOCHS: '80'\n", "OPTIMIZATION.NUM_EPOCHS"},   // quoted = string
        {"OPTIMIZATION:\n  LR_WARMUP: 1\n", "OPTIMIZATION.LR_WARMUP"},
        {"OPTIMIZATION:\n  MOMS: 0.9\n", "OPTIMIZATION.MOMS"},
        {"OPTIMIZATION:\n  MOMS: [0.9, [1]]\n", "OPTIMIZATION.MOMS.1"},
        {"OPTIMIZATION: 3\n", "OPTIMIZATION"},
        {"CLASS_NAMES: [{a: 1}]\n", "CLASS_NAMES.0"},
    };
    for (const Case& c : cases) {
        const std::string e = error_of([&] { from_text(c.yaml); });
        EXPECT_NE(e.find(std::string(c.key) + ":"), std::string::npos) << c.yaml << " -> " << e;
    }
    // an int is a valid double; True/False and lower case are booleans
    DetectorConfig c = from_text("OPTIMIZATION:\n  LR: 1\n  LR_WARMUP: true\n");
    EXPECT_DOUBLE_EQ(c.optimization.lr, 1.0);
    EXPECT_TRUE(c.optimization.lr_warmup);
}

TEST(Config, MissingFilesAndBadYaml) {
    EXPECT_NE(error_of([] { load_config(cfg_path("nope/none.yaml")); }).find("cannot open"), std::string::npos);
    const std::string e = error_of([] { from_text("DATA_CONFIG:\n  _BASE_CONFIG_: cfgs/missing.yaml\n"); });
    EXPECT_NE(e.find("cfgs/missing.yaml"), std::string::npos) << e;
    EXPECT_NE(error_of([] { from_text("MODEL: [unclosed\n"); }).find("YAML syntax error"), std::string::npos);
}

TEST(Config, SetOverrides) {
    DetectorConfig c = load_config(cfg_path("kitti_models/second.yaml"));
    apply_overrides(c, {"OPTIMIZATION.LR", "0.01", "OPTIMIZATION.NUM_EPOCHS=2",
                        "DATA_CONFIG.POINT_CLOUD_RANGE", "0,-20,-3,40,20,1",
                        "MODEL.DENSE_HEAD.ANCHOR_GENERATOR_CONFIG.1.matched_threshold=0.55",
                        "MODEL.DENSE_HEAD.LOSS_CONFIG.LOSS_WEIGHTS", "cls_weight:3,code_weights:[2,1,1,1,1,1,1]",
                        "DATA_CONFIG.FOV_POINTS_ONLY", "False", "CLASS_NAMES", "Car,Van",
                        "DATA_CONFIG.DATA_PATH=/data/a=b", "DATA_CONFIG.POINT_CLOUD_RANGE.3", "50"});
    EXPECT_DOUBLE_EQ(c.optimization.lr, 0.01);
    EXPECT_EQ(c.optimization.num_epochs, 2);
    EXPECT_EQ(c.data_config.point_cloud_range, (std::vector<double>{0, -20, -3, 50, 20, 1}));
    EXPECT_DOUBLE_EQ(c.model.dense_head.anchor_generator_config[1].matched_threshold, 0.55);
    EXPECT_DOUBLE_EQ(c.model.dense_head.loss_config.loss_weights.cls_weight, 3.0);
    EXPECT_DOUBLE_EQ(c.model.dense_head.loss_config.loss_weights.loc_weight, 2.0);  // merged
    EXPECT_DOUBLE_EQ(c.model.dense_head.loss_config.loss_weights.code_weights[0], 2.0);
    EXPECT_FALSE(c.data_config.fov_points_only);
    EXPECT_EQ(c.class_names, (std::vector<std::string>{"Car", "Van"}));
    EXPECT_EQ(c.data_config.data_path, "/data/a=b");

    struct Bad { const char* key; const char* value; const char* msg; };
    const Bad bad[] = {
        {"OPTIMIZATION.NUM_EPOCHS", "2.5", "expected an integer"},
        {"OPTIMIZATION.LR", "abc", "expected a number"},
        {"OPTIMIZATION.NO_SUCH", "1", "no key 'NO_SUCH'"},
        {"NO_SUCH", "1", "no top-level key"},
        {"OPTIMIZATION.LR.X", "1", "is a value"},
        {"MODEL.ROI_HEAD.DP_RATIO", "0.1", "not present"},
        {"MODEL.DENSE_HEAD.ANCHOR_GENERATOR_CONFIG.7.matched_threshold", "0.5", "not an index"},
        {"DATA_CONFIG.FOV_POINTS_ONLY", "yes", "True or False"},
        {"OPTIMIZATION..LR", "1", "empty key"},
    };
    for (const Bad& b : bad) {
        const std::string e = error_of([&] { apply_override(c, b.key, b.value); });
        EXPECT_NE(e.find(b.msg), std::string::npos) << b.key << " " << b.value << " -> " << e;
        EXPECT_NE(e.find(b.key), std::string::npos) << e;
    }
    EXPECT_NE(error_of([&] { apply_overrides(c, {"OPTIMIZATION.LR"}); }).find("missing value"), std::string::npos);
}

TEST(Config, ValidateCatchesInconsistencies) {
    DetectorConfig c = load_config(cfg_path("kitti_models/second_iou.yaml"));
    DetectorConfig a = c;
    a.class_names = {"Car", "Cyclist", "Pedestrian"};
    EXPECT_NE(error_of([&] { validate_config(a); }).find("ANCHOR_GENERATOR_CONFIG"), std::string::npos);
    a = c;
    a.model.map_to_bev.num_bev_features = 128;
    EXPECT_NE(error_of([&] { validate_config(a); }).find("128 x 2"), std::string::npos);
    a = c;
    a.model.backbone_2d.num_upsample_filters = {128, 128};
    EXPECT_NE(error_of([&] { validate_config(a); }).find("IN_CHANNEL"), std::string::npos);
    a = c;
    a.model.roi_head.reset();
    EXPECT_NE(error_of([&] { validate_config(a); }).find("needs a ROI_HEAD"), std::string::npos);
    a = c;
    a.model.backbone_2d.upsample_strides = {1, 1};
    EXPECT_NE(error_of([&] { validate_config(a); }).find("same resolution"), std::string::npos);
}

// The transform_points_to_voxels entry's VOXEL_SIZE, for editing.
std::vector<double>& voxel_size_of(DetectorConfig& c) {
    for (DataProcessorConfig& p : c.data_config.data_processor)
        if (p.name == "transform_points_to_voxels") return p.voxel_size;
    throw Error("no transform_points_to_voxels");
}

TEST(Config, VoxelSizeThatDoesNotDivideTheRangeFailsAtValidation) {
    const DetectorConfig c = load_config(cfg_path("kitti_models/second.yaml"));
    DetectorConfig a = c;
    voxel_size_of(a) = {0.06, 0.05, 0.1};  // x: 70.4 / 0.06 = 1173.33 voxels
    std::string e = error_of([&] { validate_config(a); });
    for (const char* want : {"kitti_models/second.yaml", "DATA_CONFIG.POINT_CLOUD_RANGE", "DATA_PROCESSOR.VOXEL_SIZE",
                             "x: the range 0 .. 70.4", "1173.33 voxels of 0.06 m", "must divide"})
        EXPECT_NE(e.find(want), std::string::npos) << want << " in: " << e;
    // The model refuses it in its constructor, before the BEV backbone or the anchors exist.
    Rng rng(0);
    EXPECT_NE(error_of([&] { SECONDNet net(a, rng); }).find("must divide"), std::string::npos);
    a = c;
    apply_overrides(a, {"DATA_CONFIG.POINT_CLOUD_RANGE=0,-40,-3,70.4,40,1.05"});  // z: 4.05 / 0.1
    e = error_of([&] { validate_config(a); });
    EXPECT_NE(e.find("z: the range -3 .. 1.05"), std::string::npos) << e;
    a = c;
    voxel_size_of(a) = {0.1, 0.1, 0.1};  // divides: 704 x 800 x 40 (the BEV map 88 x 100)
    EXPECT_NO_THROW(validate_config(a));
}

TEST(Config, EnormousGridIsRefusedWithTheEstimate) {
    DetectorConfig a = load_config(cfg_path("kitti_models/second.yaml"));
    voxel_size_of(a) = {0.001, 0.001, 0.1};
    const std::string e = error_of([&] { validate_config(a); });
    // 8800 x 10000 BEV pixels x 256 features x 4 bytes = 90.1 GB
    for (const char* want : {"kitti_models/second.yaml", "DATA_PROCESSOR.VOXEL_SIZE", "grid 70400 x 80000 x 40 cells",
                             "BEV map 8800 x 10000 x 256 features needs ~90.1 GB per frame", "at most 2 GB"})
        EXPECT_NE(e.find(want), std::string::npos) << want << " in: " << e;
    voxel_size_of(a) = {1e-9, 1e-9, 0.1};  // 7e10 voxels per axis: refused before any int32 grid exists
    EXPECT_NE(error_of([&] { validate_config(a); }).find("grid 70400000000 x 80000000000 x 40 cells"),
              std::string::npos);
    voxel_size_of(a) = {0.0125, 0.0125, 0.1};  // 4x KITTI's resolution: 577 MB, allowed
    EXPECT_NO_THROW(validate_config(a));
}

TEST(Config, BevBackboneStridesMustMatchTheGrid) {
    const DetectorConfig c = load_config(cfg_path("kitti_models/second.yaml"));
    DetectorConfig a = c;
    // 1400 voxels in x: VoxelBackBone8x gives 175 columns, level 1 (stride 2) 88, its deblock 176.
    apply_overrides(a, {"DATA_CONFIG.POINT_CLOUD_RANGE=0,-40,-3,70,40,1"});
    std::string e = error_of([&] { validate_config(a); });
    for (const char* want : {"kitti_models/second.yaml", "MODEL.BACKBONE_2D.LAYER_STRIDES", "a 175 x 200 BEV map",
                             "deblock 1 gives 176 x 200", "grid / 8 = 175 x 200", "multiples of 16"})
        EXPECT_NE(e.find(want), std::string::npos) << want << " in: " << e;
    a = c;
    // 1404 voxels: the 3-D backbone's map has 176 columns (ceil), the anchors' 175 (floor).
    apply_overrides(a, {"DATA_CONFIG.POINT_CLOUD_RANGE=0,-40,-3,70.2,40,1"});
    e = error_of([&] { validate_config(a); });
    EXPECT_NE(e.find("deblock 0 gives 176 x 200"), std::string::npos) << e;
    a = c;  // the same grid with one level of stride 1 runs
    apply_overrides(a, {"DATA_CONFIG.POINT_CLOUD_RANGE=0,-40,-3,70,40,1", "MODEL.BACKBONE_2D.LAYER_NUMS=5",
                        "MODEL.BACKBONE_2D.LAYER_STRIDES=1", "MODEL.BACKBONE_2D.NUM_FILTERS=128",
                        "MODEL.BACKBONE_2D.UPSAMPLE_STRIDES=1", "MODEL.BACKBONE_2D.NUM_UPSAMPLE_FILTERS=256"});
    a.model.roi_head.reset();
    EXPECT_NO_THROW(validate_config(a));
    a = c;
    a.model.backbone_2d.upsample_strides = {1, 4};
    EXPECT_NE(error_of([&] { validate_config(a); }).find("does not divide the stride 2"), std::string::npos);
}

TEST(Config, GridInfoOfTheShippedConfigs) {
    DetectorConfig k = load_config(cfg_path("kitti_models/second_iou.yaml"));
    sparse::GridInfo g = grid_info(k);
    EXPECT_EQ(g.grid_size, (std::array<int32_t, 3>{1408, 1600, 40}));
    EXPECT_EQ(g.bev_stride, 8);  // VoxelBackBone8x's 8 x (LAYER_STRIDES 1, 2 / UPSAMPLE_STRIDES 1, 2)
    EXPECT_EQ(g.bev_size, (std::array<int32_t, 2>{176, 200}));
    EXPECT_DOUBLE_EQ(g.bev_pixel_x(), 0.4);
    EXPECT_EQ(g.point_cloud_range, (std::array<double, 6>{0, -40, -3, 70.4, 40, 1}));
    g = grid_info(load_config(cfg_path("waymo/second_iou.yaml")));
    EXPECT_EQ(g.grid_size, (std::array<int32_t, 3>{1504, 1504, 40}));
    EXPECT_EQ(g.bev_size, (std::array<int32_t, 2>{188, 188}));
    apply_overrides(k, {"MODEL.BACKBONE_2D.LAYER_STRIDES=2,2"});  // both levels at 1/16
    g = grid_info(k);
    EXPECT_EQ(g.bev_stride, 16);
    EXPECT_EQ(g.bev_size, (std::array<int32_t, 2>{88, 100}));
    EXPECT_DOUBLE_EQ(g.bev_pixel_y(), 0.8);
    // and validation then asks the anchors and the ROI pooling for that stride
    EXPECT_NE(error_of([&] { validate_config(k); }).find("feature_map_stride must equal the BEV stride 16"),
              std::string::npos);
    std::string why;
    EXPECT_EQ(bev_backbone_factor(k.model.backbone_2d, &why), 2);
    k.model.backbone_2d.upsample_strides = {1, 1};
    EXPECT_EQ(bev_backbone_factor(k.model.backbone_2d, &why), 0);
    EXPECT_NE(why.find("same resolution"), std::string::npos) << why;
}

TEST(Config, TagAndGroupPath) {
    EXPECT_EQ(config_tag("data/cfgs/kitti_models/pv_rcnn.yaml"), "pv_rcnn");
    EXPECT_EQ(config_exp_group_path("data/cfgs/kitti_models/pv_rcnn.yaml"), "kitti_models");
    EXPECT_EQ(config_exp_group_path("/x/cfgs/waymo_general/secondiou/secondiou.yaml"), "waymo_general/secondiou");
    EXPECT_EQ(config_exp_group_path("cfgs/top.yaml"), "");
    EXPECT_EQ(config_exp_group_path("/tmp/my.yaml"), "");
    EXPECT_EQ(config_exp_group_path("/tmp/mycfgs/a/my.yaml"), "");
}

// A key given twice in one mapping: yaml-cpp would keep the first value, OpenPCDet's PyYAML the
// last, so the same file would train two different models. It is an error naming file and lines.
TEST(Config, DuplicateKeysAreErrorsNamingFileAndLines) {
    std::string e = error_of([] { from_text("OPTIMIZATION:\n    LR: 0.003\n    NUM_EPOCHS: 2\n    LR: 0.01\n"); });
    EXPECT_NE(e.find("test.yaml:4"), std::string::npos) << e;
    EXPECT_NE(e.find("'LR' given twice"), std::string::npos) << e;
    EXPECT_NE(e.find("first at line 2"), std::string::npos) << e;
    // top level, inside a list of mappings, in flow style
    e = error_of([] { from_text("CLASS_NAMES: ['Car']\nCLASS_NAMES: ['Pedestrian']\n"); });
    EXPECT_NE(e.find("test.yaml:2"), std::string::npos) << e;
    e = error_of([] { from_text("DATA_CONFIG:\n  DATA_PROCESSOR:\n    - NAME: mask_points_and_boxes_outside_range\n"
                                "      REMOVE_OUTSIDE_BOXES: True\n      REMOVE_OUTSIDE_BOXES: False\n"); });
    EXPECT_NE(e.find("test.yaml:5"), std::string::npos) << e;
    e = error_of([] { from_text("OPTIMIZATION: {LR: 0.1, LR: 0.2}\n"); });
    EXPECT_NE(e.find("'LR' given twice"), std::string::npos) << e;
    // in a file (and a base file) the error names that file
    const std::string dir = (std::filesystem::temp_directory_path() / ("lsf_cfg_dup_" + std::to_string(getpid()))).string();
    std::filesystem::create_directories(dir);
    {
        std::ofstream(dir + "/base.yaml") << "CLASS_NAMES: ['Car']\nOPTIMIZATION:\n    LR: 0.1\n    LR: 0.2\n";
        std::ofstream(dir + "/top.yaml") << "_BASE_CONFIG_: " << dir << "/base.yaml\n";
    }
    e = error_of([&] { load_config(dir + "/top.yaml"); });
    EXPECT_NE(e.find(dir + "/base.yaml:4"), std::string::npos) << e;
    // different mappings may use the same key
    EXPECT_NO_THROW(from_text("MODEL:\n    NAME: SECONDNet\n    VFE:\n        NAME: MeanVFE\n"));
    std::filesystem::remove_all(dir);
}

// An error a --set override causes names the override, not the YAML file it was applied to.
TEST(Config, ErrorsCausedBySetNameTheOverride) {
    const std::string file = cfg_path("kitti_models/second_iou.yaml");
    DetectorConfig c = load_config(file);
    EXPECT_NO_THROW(validate_config(c));
    DetectorConfig a = c;
    apply_overrides(a, {"OPTIMIZATION.LR=-1"});
    std::string e = error_of([&] { validate_config(a); });
    EXPECT_NE(e.find("--set OPTIMIZATION.LR=-1"), std::string::npos) << e;
    EXPECT_EQ(e.find(file), std::string::npos) << e;
    a = c;
    apply_overrides(a, {"DATA_CONFIG.DATA_PROCESSOR.2.VOXEL_SIZE", "[0.05, 0.05]"});
    e = error_of([&] { validate_config(a); });
    EXPECT_NE(e.find("--set DATA_CONFIG.DATA_PROCESSOR.2.VOXEL_SIZE=[0.05, 0.05]"), std::string::npos) << e;
    a = c;
    apply_overrides(a, {"MODEL.NAME=PointPillar"});
    e = error_of([&] { validate_config(a); });
    EXPECT_NE(e.find("--set MODEL.NAME=PointPillar"), std::string::npos) << e;
    // a cross-key check failing after an unrelated-looking override names the file and the overrides
    a = c;
    apply_overrides(a, {"MODEL.BACKBONE_3D.NUM_FILTERS=16,32,64,64,64"});
    e = error_of([&] { validate_config(a); });
    EXPECT_NE(e.find("NUM_BEV_FEATURES"), std::string::npos) << e;
    EXPECT_NE(e.find(file + " (after --set MODEL.BACKBONE_3D.NUM_FILTERS=16,32,64,64,64)"), std::string::npos) << e;
    // without overrides: the file, as before
    a = c;
    a.optimization.lr = -1;
    e = error_of([&] { validate_config(a); });
    EXPECT_NE(e.find("config " + file + ": OPTIMIZATION"), std::string::npos) << e;
}

// OPTIMIZATION.PRECISION (the training arithmetic, docs/configs.md): f32 by default, bf16 by file or
// --set, anything else refused by validate_config naming the key and the value.
TEST(Config, OptimizationPrecision) {
    DetectorConfig c = load_config(cfg_path("kitti_models/second_iou.yaml"));
    EXPECT_EQ(c.optimization.precision, "f32");
    EXPECT_EQ(from_text("OPTIMIZATION:\n  PRECISION: bf16\n").optimization.precision, "bf16");
    apply_overrides(c, {"OPTIMIZATION.PRECISION=bf16"});
    EXPECT_EQ(c.optimization.precision, "bf16");
    EXPECT_NO_THROW(validate_config(c));
    c.optimization.precision = "fp16";
    const std::string e = error_of([&] { validate_config(c); });
    EXPECT_NE(e.find("OPTIMIZATION.PRECISION"), std::string::npos) << e;
    EXPECT_NE(e.find("'fp16'"), std::string::npos) << e;
}
