// Tests of the ST3D self-training pieces (detectors/self_training/pseudo_label.h, the
// DATA_CONFIG_TAR / SELF_TRAIN config sections): the score / ignore-band rules on constructed
// detections, the memory ensemble (matching, voting, new boxes) against hand-computed results, the
// pseudo-label file (exact round trip, errors naming the line), the epoch and curriculum rules, an
// ignored pseudo-label reaching the anchor assigner as ignored, and the config checks.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "detectors/config/config.h"
#include "detectors/datasets/dataset.h"
#include "detectors/dense_heads/anchor_head_single.h"
#include "detectors/self_training/pseudo_label.h"
#include "lib/core/check.h"
#include "tests/detectors/assigner_fixture.h"
#include "tests/detectors/sim_fixture.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::det;
using lsf::test::error_of;

namespace {

Box3D cube(double x, double size = 2.0) { return {x, 0, 0, size, size, size, 0}; }
PseudoBox pb(double x, int label, float score, int counter) { return {cube(x), label, score, counter}; }

MemoryEnsembleConfig ensemble(bool voting) {
    MemoryEnsembleConfig c;
    c.enabled = true;
    c.iou_thresh = 0.1;
    c.memory_voting.enabled = voting;
    c.memory_voting.ignore_thresh = 2;
    c.memory_voting.rm_thresh = 3;
    return c;
}

void expect_box(const PseudoBox& p, double x, int label, float score, int counter) {
    EXPECT_DOUBLE_EQ(p.box.x, x);
    EXPECT_EQ(p.label, label);
    EXPECT_FLOAT_EQ(p.score, score);
    EXPECT_EQ(p.counter, counter);
}

const std::string kData = std::string(LSF_SOURCE_DIR) + "/data";

DetectorConfig st3d_config(const std::vector<std::string>& sets = {}) {
    DetectorConfig c = load_config(kData + "/cfgs/sim/st3d_second_iou.yaml");
    apply_overrides(c, sets);
    return c;
}

}  // namespace

TEST(PseudoLabelRules, ScoreAndIgnoreBand) {
    Detections d;
    const std::vector<float> scores{0.9f, 0.6f, 0.59f, 0.25f, 0.2f, 0.19f};
    for (size_t i = 0; i < scores.size(); ++i) {
        d.boxes.push_back(cube(10.0 * double(i)));
        d.scores.push_back(scores[i]);
        d.labels.push_back(1);
    }
    // >= 0.6 positive, [0.2, 0.6) ignored (-1), < 0.2 dropped; the order of the detections kept.
    const FramePseudoLabels p = pseudo_labels_from_detections(d, {0.6}, {0.2});
    ASSERT_EQ(p.size(), 5u);
    const std::vector<int> labels{1, 1, -1, -1, -1};
    for (size_t i = 0; i < p.size(); ++i) {
        EXPECT_EQ(p[i].label, labels[i]) << i;
        EXPECT_DOUBLE_EQ(p[i].box.x, 10.0 * double(i));
        EXPECT_FLOAT_EQ(p[i].score, scores[i]);
        EXPECT_EQ(p[i].counter, 0);
    }
    // No NEG_THRESH: nothing dropped, the 0.19 box ignored.
    const FramePseudoLabels all = pseudo_labels_from_detections(d, {0.6}, {});
    ASSERT_EQ(all.size(), 6u);
    EXPECT_EQ(all[5].label, -1);
}

TEST(PseudoLabelRules, PerClassThresholds) {
    Detections d;
    d.boxes = {cube(0), cube(10), cube(20), cube(30)};
    d.scores = {0.5f, 0.5f, 0.35f, 0.35f};
    d.labels = {1, 2, 1, 2};
    // class 1: pos 0.6, neg 0.4; class 2: pos 0.45, neg 0.3
    const FramePseudoLabels p = pseudo_labels_from_detections(d, {0.6, 0.45}, {0.4, 0.3});
    ASSERT_EQ(p.size(), 3u);
    EXPECT_EQ(p[0].label, -1);  // 0.5 < 0.6: ignored Car
    EXPECT_EQ(p[1].label, 2);   // 0.5 >= 0.45
    EXPECT_EQ(p[2].label, -2);  // 0.35 in [0.3, 0.45); the class-1 0.35 < 0.4 was dropped
    EXPECT_DOUBLE_EQ(p[2].box.x, 30);
    d.labels[0] = 3;
    EXPECT_NE(error_of([&] { pseudo_labels_from_detections(d, {0.6, 0.45}, {0.4, 0.3}); }).find("label 3"),
              std::string::npos);
}

TEST(MemoryEnsemble, MatchingVotingAndNewBoxes) {
    // 2 m cubes on the x axis: offset 1 m -> IoU 4 / 12 = 1/3 (matched at 0.1); 10 m apart -> 0.
    const FramePseudoLabels old{pb(0, 1, 0.7f, 1), pb(10, 1, 0.9f, 0), pb(20, 1, 0.8f, 1), pb(30, 1, 0.95f, 2)};
    const FramePseudoLabels cur{pb(1, 1, 0.8f, 0), pb(10, 1, 0.5f, 0), pb(50, 1, 0.65f, 0)};
    const FramePseudoLabels m = consistency_ensemble(old, cur, ensemble(true));
    ASSERT_EQ(m.size(), 4u);
    expect_box(m[0], 1, 1, 0.8f, 0);    // matched, the new box scores higher: replaced, counter reset
    expect_box(m[1], 10, 1, 0.9f, 0);   // matched, the old box scores higher: kept, counter reset
    expect_box(m[2], 20, -1, 0.8f, 2);  // unmatched: 1 -> 2 = IGNORE_THRESH: ignored
    expect_box(m[3], 50, 1, 0.65f, 0);  // new (the 30 m box reached RM_THRESH 3: removed)

    // Without voting the unmatched boxes stay as they were.
    const FramePseudoLabels n = consistency_ensemble(old, cur, ensemble(false));
    ASSERT_EQ(n.size(), 5u);
    expect_box(n[2], 20, 1, 0.8f, 1);
    expect_box(n[3], 30, 1, 0.95f, 2);
    expect_box(n[4], 50, 1, 0.65f, 0);

    // A 1.8 m offset: IoU 0.8 / 15.2 = 0.053 < 0.1: no match, both kept.
    const FramePseudoLabels far = consistency_ensemble({pb(0, 1, 0.7f, 0)}, {pb(1.8, 1, 0.9f, 0)}, ensemble(true));
    ASSERT_EQ(far.size(), 2u);
    expect_box(far[0], 0, 1, 0.7f, 1);
    expect_box(far[1], 1.8, 1, 0.9f, 0);
}

TEST(MemoryEnsemble, EmptyRoundsAndTies) {
    const FramePseudoLabels old{pb(0, 1, 0.7f, 2), pb(10, -1, 0.4f, 0)};
    // No new box: every counter + 1 and nothing ignored or removed (ST3D's early return).
    const FramePseudoLabels a = consistency_ensemble(old, {}, ensemble(true));
    ASSERT_EQ(a.size(), 2u);
    expect_box(a[0], 0, 1, 0.7f, 3);
    expect_box(a[1], 10, -1, 0.4f, 1);
    // No old box: the new round as it is.
    const FramePseudoLabels b = consistency_ensemble({}, old, ensemble(true));
    ASSERT_EQ(b.size(), 2u);
    expect_box(b[0], 0, 1, 0.7f, 2);
    // Two new boxes at the same IoU: the first is the match (a higher score replaces the old box).
    const FramePseudoLabels t = consistency_ensemble({pb(0, 1, 0.5f, 0)}, {pb(1, 1, 0.6f, 0), pb(-1, 1, 0.9f, 0)},
                                                     ensemble(true));
    ASSERT_EQ(t.size(), 1u);
    expect_box(t[0], 1, 1, 0.6f, 0);
}

TEST(MemoryEnsemble, PerClass) {
    // A Car and a Pedestrian (label 2) at the same place do not match each other.
    const FramePseudoLabels old{pb(0, 1, 0.7f, 0)};
    const FramePseudoLabels cur{pb(0, -2, 0.9f, 0)};
    const FramePseudoLabels m = memory_ensemble(old, cur, ensemble(true));
    ASSERT_EQ(m.size(), 2u);
    expect_box(m[0], 0, 1, 0.7f, 1);   // class 1: no new box, counter + 1
    expect_box(m[1], 0, -2, 0.9f, 0);  // class 2: no old box
    EXPECT_TRUE(memory_ensemble({}, {}, ensemble(true)).empty());
    // One class: the same as consistency_ensemble (a match replaces the old box).
    const FramePseudoLabels one = memory_ensemble(old, {pb(0, 1, 0.9f, 0)}, ensemble(true));
    ASSERT_EQ(one.size(), 1u);
    expect_box(one[0], 0, 1, 0.9f, 0);
}

TEST(PseudoLabelFile, RoundTripIsExactAndErrorsNameTheLine) {
    namespace fs = std::filesystem;
    const std::string dir = (fs::temp_directory_path() / ("lsf_ps_" + std::to_string(::getpid()))).string();
    fs::create_directories(dir);
    PseudoLabelSet s;
    s.epoch = 4;
    s.frames["000001"] = {{{1.0 / 3.0, -2.718281828459045, 0.1, 3.9, 1.6, 1.56, -3.14159}, 1, 0.61234567f, 0},
                          {{5, 6, 7, 1, 1, 1, 0}, -1, 0.25f, 2}};
    s.frames["000002"] = {};
    const std::string path = dir + "/ps_label_e4.txt";
    write_pseudo_labels(path, s);
    const PseudoLabelSet r = read_pseudo_labels(path);
    EXPECT_EQ(r.epoch, 4);
    ASSERT_EQ(r.frames.size(), 2u);
    EXPECT_TRUE(r.frames.at("000002").empty());
    const FramePseudoLabels& f = r.frames.at("000001");
    ASSERT_EQ(f.size(), 2u);
    EXPECT_EQ(f[0].box.x, 1.0 / 3.0);  // bit for bit
    EXPECT_EQ(f[0].box.y, -2.718281828459045);
    EXPECT_EQ(f[0].score, 0.61234567f);
    EXPECT_EQ(f[1].label, -1);
    EXPECT_EQ(f[1].counter, 2);
    EXPECT_EQ(pseudo_labels_to_text(r), pseudo_labels_to_text(s));
    const PseudoLabelCounts c = count_pseudo_labels(r);
    EXPECT_EQ(c.positive, 1);
    EXPECT_EQ(c.ignored, 1);
    EXPECT_EQ(c.frames, 2);
    const uint64_t h = file_fingerprint(path);

    // A damaged value: the error names the file and its line (line 6: the first box).
    std::string text = pseudo_labels_to_text(s);
    const size_t at = text.find("0.33333");
    text.replace(at, 7, "0.3x333");
    std::ofstream(path) << text;
    const std::string e = error_of([&] { read_pseudo_labels(path); });
    EXPECT_NE(e.find(path + ":6:"), std::string::npos) << e;
    EXPECT_NE(file_fingerprint(path), h);
    std::ofstream(path) << "epoch 1\n";
    EXPECT_NE(error_of([&] { read_pseudo_labels(path); }).find("not a pseudo-label file"), std::string::npos);
    fs::remove_all(dir);
}

TEST(SelfTrainSchedule, PseudoLabelEpochsAndCurriculum) {
    SelfTrainConfig s;
    s.update_pseudo_label = {0, 3};
    s.update_pseudo_label_interval = 4;
    const std::vector<int> expect{1, 0, 0, 1, 1, 0, 0, 0, 1};
    for (int e = 0; e < 9; ++e) EXPECT_EQ(is_pseudo_label_epoch(s, e), bool(expect[size_t(e)])) << e;
    s.prog_aug.update_aug = {5, 10, 20, 25};
    EXPECT_EQ(prog_aug_level(s, 9), 0);  // disabled
    s.prog_aug.enabled = true;
    EXPECT_EQ(prog_aug_level(s, 4), 0);
    EXPECT_EQ(prog_aug_level(s, 5), 1);
    EXPECT_EQ(prog_aug_level(s, 24), 3);
    EXPECT_EQ(prog_aug_level(s, 29), 4);

    const DetectorConfig c = st3d_config();
    const DataAugmentorConfig a = prog_aug_config(c.data_config_tar->data.data_augmentor, 1.1, 2);
    ASSERT_EQ(a.aug_config_list.size(), 5u);
    // half-widths x 1.21 about 1 (scalings) and 0 (rotations); the flip untouched
    EXPECT_NEAR(a.aug_config_list[0].scale_uniform_noise[0], 1 - 0.05 * 1.21, 1e-12);
    EXPECT_NEAR(a.aug_config_list[0].scale_uniform_noise[1], 1 + 0.05 * 1.21, 1e-12);
    EXPECT_NEAR(a.aug_config_list[1].rot_uniform_noise[1], 0.38539816 * 1.21, 1e-12);
    EXPECT_DOUBLE_EQ(a.aug_config_list[1].rot_prob, 0.8);
    EXPECT_NEAR(a.aug_config_list[3].world_rot_angle[0], -0.78539816 * 1.21, 1e-12);
    EXPECT_NEAR(a.aug_config_list[4].world_scale_range[1], 1 + 0.03 * 1.21, 1e-12);
    DataAugmentorConfig bad = c.data_config_tar->data.data_augmentor;
    bad.aug_config_list[4].world_scale_range = {0.9, 1.05};
    EXPECT_NE(error_of([&] { prog_aug_config(bad, 1.1, 1); }).find("random_world_scaling"), std::string::npos);
}

TEST(SelfTrainIgnore, AnIgnoreBandBoxIsIgnoredByTheAnchorAssigner) {
    // A detection in the ignore band becomes label -1; as ground truth, the anchors it wins are ignored.
    Detections d;
    d.boxes = {{1.5, 1.5, -0.25, 2, 1, 1.5, 0}, {1.5, 3.5, -0.25, 2, 1, 1.5, 0}};
    d.scores = {0.8f, 0.4f};
    d.labels = {1, 1};
    const FramePseudoLabels p = pseudo_labels_from_detections(d, {0.6}, {0.2});
    GtBoxes g;
    for (const PseudoBox& b : p) {
        g.boxes.insert(g.boxes.end(), {float(b.box.x), float(b.box.y), float(b.box.z), float(b.box.l), float(b.box.w),
                                       float(b.box.h), float(b.box.yaw)});
        g.labels.push_back(b.label);
    }
    AnchorHeadConfig h;
    h.anchor_generator_config = {det::test::tiny_anchor("Car", 0.6, 0.3)};
    AnchorSet s = build_anchor_set(h, {"Car"}, det::test::kTinyGrid);
    const AnchorTargets t = AxisAlignedTargetAssigner(h, s).assign(g);
    EXPECT_EQ(t.labels[det::test::idx(1, 1, 0)], 1);   // the positive pseudo-label
    EXPECT_EQ(t.labels[det::test::idx(3, 1, 0)], -1);  // IoU 1 with the ignored one: ignored, not positive
    EXPECT_EQ(t.num_positives(), 1);
}

TEST(SelfTrainIgnore, IgnoredNamesBecomeNegativeLabelsAndLabelsAreNotRead) {
    // A frame read with read_labels = false has no boxes; boxes named "ignored:Car" come out of
    // finish_frame as label -1, other classes are dropped as usual, the order is kept.
    const std::string root = det::test::make_sim_root("st3d_ignore", 1);
    DetectorConfig c = det::test::tiny_sim_second();
    apply_overrides(c, {"DATA_CONFIG.DATA_AUGMENTOR.DISABLE_AUG_LIST=gt_sampling,random_world_flip,"
                        "random_world_rotation,random_world_scaling"});
    const DetectionDataset labelled(c, root, true), blind(c, root, true, "", false);
    EXPECT_FALSE(labelled.load_frame(0).boxes.empty());  // the frame has labels ...
    augment::AugFrame a = blind.load_frame(0);
    EXPECT_TRUE(a.boxes.empty());                          // ... which read_labels = false never reads
    a.boxes = {{8, 0, -1, 3.9, 1.6, 1.56, 0}, {12, 3, -1, 3.9, 1.6, 1.56, 0}, {16, -3, -1, 0.8, 0.6, 1.7, 0},
               {20, 0, -1, 3.9, 1.6, 1.56, 0}};
    a.names = {"Car", std::string(kIgnoredNamePrefix) + "Car", std::string(kIgnoredNamePrefix) + "Pedestrian",
               std::string(kIgnoredNamePrefix) + "Car"};
    Rng rng(3);
    const FrameData f = blind.finish_frame(a, rng, "test frame");
    EXPECT_EQ(f.gt.labels, (std::vector<int>{1, -1, -1}));
    ASSERT_EQ(f.gt.boxes.size(), 21u);
    EXPECT_FLOAT_EQ(f.gt.boxes[7], 12.f);
    EXPECT_FLOAT_EQ(f.gt.boxes[14], 20.f);
    std::filesystem::remove_all(root);
}

TEST(SelfTrainConfig, ShippedConfigAndChecks) {
    const DetectorConfig c = st3d_config();
    ASSERT_TRUE(c.self_train && c.data_config_tar);
    validate_config(c);
    EXPECT_EQ(c.self_train->score_thresh, std::vector<double>{0.6});
    EXPECT_TRUE(c.self_train->memory_ensemble.memory_voting.enabled);
    EXPECT_EQ(c.data_config_tar->data.shift_coor, (std::vector<double>{0, 0, -0.36}));
    // --set reaches the target's keys (the experiment runner points DATA_PATH at a domain).
    const DetectorConfig s = st3d_config({"DATA_CONFIG_TAR.DATA_PATH=/x/nus", "DATA_CONFIG_TAR.SHIFT_COOR=[0,0,1.8]"});
    EXPECT_EQ(s.data_config_tar->data.data_path, "/x/nus");
    EXPECT_EQ(s.data_config_tar->data.shift_coor, (std::vector<double>{0, 0, 1.8}));
    // The YAML round trip keeps both sections.
    ConfigLoadOptions o;
    o.data_dir = kData;
    const DetectorConfig back = load_config_string(config_to_yaml(s), "back.yaml", o);
    EXPECT_EQ(config_to_yaml(back), config_to_yaml(s));

    auto err = [&](const std::vector<std::string>& sets) {
        return error_of([&] { validate_config(st3d_config(sets)); });
    };
    EXPECT_NE(err({"SELF_TRAIN.SCORE_THRESH=[0.6,0.5]"}).find("SELF_TRAIN.SCORE_THRESH"), std::string::npos);
    EXPECT_NE(err({"SELF_TRAIN.NEG_THRESH=[0.7]"}).find("SELF_TRAIN.NEG_THRESH"), std::string::npos);
    EXPECT_NE(err({"SELF_TRAIN.UPDATE_PSEUDO_LABEL=[2]"}).find("INIT_PS"), std::string::npos);
    EXPECT_TRUE(err({"SELF_TRAIN.UPDATE_PSEUDO_LABEL=[2]", "SELF_TRAIN.INIT_PS=/tmp/ps.txt"}).empty());
    EXPECT_NE(err({"SELF_TRAIN.MEMORY_ENSEMBLE.NAME=nms_ensemble"}).find("not implemented"), std::string::npos);
    EXPECT_NE(err({"DATA_CONFIG_TAR.DATA_AUGMENTOR.AUG_CONFIG_LIST.0.NAME=gt_sampling"}).find("gt_sampling"),
              std::string::npos);
    EXPECT_NE(err({"DATA_CONFIG_TAR.POINT_CLOUD_RANGE=[0,-20,-3,40,20,1]"}).find("POINT_CLOUD_RANGE"),
              std::string::npos);
    EXPECT_NE(err({"DATA_CONFIG_TAR.POINT_FEATURE_ENCODING.used_feature_list=x,y,z,intensity"}).find("used_feature_list"),
              std::string::npos);
    // Strict keys: an unknown key of either section names the file, the line and the key.
    const std::string bad = "_BASE_CONFIG_: cfgs/sim/st3d_second_iou.yaml\nSELF_TRAIN:\n    SCORE_THRES: [0.5]\n";
    const std::string e = error_of([&] { load_config_string(bad, "bad.yaml", o); });
    EXPECT_NE(e.find("bad.yaml:3"), std::string::npos) << e;
    EXPECT_NE(e.find("SCORE_THRES"), std::string::npos) << e;
    // One section without the other.
    DetectorConfig half = st3d_config();
    half.data_config_tar.reset();
    EXPECT_NE(error_of([&] { validate_config(half); }).find("DATA_CONFIG_TAR"), std::string::npos);
}
