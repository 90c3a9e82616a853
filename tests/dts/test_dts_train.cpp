// DTS training through det::train_model with the DTS step (detectors/dts/dts_trainer.h) on tiny
// simulated roots (data/cfgs/sim/dts_second_iou_tiny.yaml): the EMA teacher after one step equals
// the hand blend of its start and the updated student; the target's label files are never read
// (corrupted or deleted, the run is byte-identical); runs are deterministic per seed; a run stopped
// inside an epoch resumes exactly (teacher and pseudo-labels from the checkpoint); the source loss
// and the ignored pseudo-labels reach the loss; config errors name the key.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "detectors/config/config.h"
#include "detectors/detector.h"
#include "detectors/dts/dts_trainer.h"
#include "detectors/self_training/st3d_trainer.h"
#include "detectors/train_utils/train_utils.h"
#include "lib/io/io_util.h"
#include "lib/sim/simulator.h"
#include "nn/checkpoint.h"
#include "tests/detectors/sim_fixture.h"
#include "tests/run_util.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::det;
using namespace lsf::test;
namespace fs = std::filesystem;

namespace {

std::string make_root(const std::string& tag, int n, uint64_t seed, int cars_lo, int cars_hi) {
    sim::SimProfile p;
    p.sensor.beams = 32;
    p.sensor.points_per_beam = 700;
    p.scene.label_max_range = 22;
    p.scene.label_fov_deg = {-60, 60};
    p.scene.classes = {sim::default_class("Car")};
    p.scene.classes[0].count = {cars_lo, cars_hi};
    return det::test::write_sim_root("dts_" + tag, p, seed, n);
}

DetectorConfig tiny_dts(const std::string& target) {
    DetectorConfig c = load_config(std::string(LSF_SOURCE_DIR) + "/data/cfgs/sim/dts_second_iou_tiny.yaml");
    apply_overrides(c, {"DATA_CONFIG_TAR.DATA_PATH=" + target});
    validate_config(c);
    return c;
}

TrainOptions options(const std::string& root, const std::string& out, int epochs = 2) {
    TrainOptions o;
    o.data_root = root;
    o.out_dir = out;
    o.epochs = epochs;
    o.batch_size = 1;
    o.keep_last = 1;
    o.step = dts_step_factory({});
    return o;
}

std::vector<float> floats(const std::vector<uint8_t>& b) {
    std::vector<float> v(b.size() / sizeof(float));
    std::memcpy(v.data(), b.data(), v.size() * sizeof(float));
    return v;
}

class DtsTrain : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        source_ = make_root("source", 3, 31, 3, 4);
        target_ = make_root("target", 3, 32, 4, 6);
    }
    static void TearDownTestSuite() {
        fs::remove_all(source_);
        fs::remove_all(target_);
    }
    static std::string source_, target_;
};
std::string DtsTrain::source_, DtsTrain::target_;

}  // namespace

TEST_F(DtsTrain, EmaTeacherAfterOneStepIsTheHandBlend) {
    DetectorConfig c = tiny_dts(target_);
    c.model.mean_teacher.ema_model_alpha = 0.9;  // a visible move
    TrainOptions o = options(source_, source_ + "/ema");
    o.max_iters = 1;
    const TrainResult r = train_model(c, o);
    ASSERT_EQ(r.iterations, 1);
    const auto rec = checkpoint_records(r.last_checkpoint);
    // The start: the model train_model builds from the seed (teacher = student at step 0).
    Rng init(o.seed);
    const std::unique_ptr<Detector3D> start = build_detector(c, init);
    int params = 0, moved = 0;
    for (const nn::NamedTensor& p : start->module().named_parameters()) {
        const std::vector<float> t0 = p.tensor.to_vector<float>();
        const std::vector<float> s1 = floats(rec.at("model_state/" + p.name));
        const std::vector<float> t1 = floats(rec.at("extra/dts/teacher/" + p.name));
        ASSERT_EQ(t0.size(), s1.size());
        for (size_t i = 0; i < t0.size(); ++i) {
            ASSERT_EQ(t1[i], float(0.9 * double(t0[i]) + (1.0 - 0.9) * double(s1[i]))) << p.name << " " << i;
            moved += s1[i] != t0[i];
        }
        ++params;
    }
    EXPECT_GT(params, 10);
    EXPECT_GT(moved, 100);  // the student did move, so the blend is not trivially the start
}

TEST_F(DtsTrain, TargetLabelsAreNeverRead) {
    const TrainResult a = train_model(tiny_dts(target_), options(source_, source_ + "/labels_ok"));
    // The same target with every label file replaced by garbage, and with label_2 deleted.
    const std::string bad = target_ + "_garbage", none = target_ + "_nolabels";
    for (const std::string& d : {bad, none}) {
        fs::remove_all(d);
        fs::copy(target_, d, fs::copy_options::recursive);
    }
    int corrupted = 0;
    for (const auto& e : fs::directory_iterator(bad + "/training/label_2")) {
        std::ofstream(e.path()) << "Car not-a-number 0 0 0 0 0 0 x y z\n\x01\x02 garbage\n";
        ++corrupted;
    }
    ASSERT_EQ(corrupted, 3);
    fs::remove_all(none + "/training/label_2");
    // The corruption is real: a labelled reader of that root fails.
    EXPECT_NE(error_of([&] { DetectionDataset(St3dStep::target_config(tiny_dts(bad), 0), bad, true).get_item(0, 1, 0); }), "");
    const TrainResult b = train_model(tiny_dts(bad), options(source_, source_ + "/labels_bad"));
    const TrainResult n = train_model(tiny_dts(none), options(source_, source_ + "/labels_none"));
    EXPECT_EQ(metrics_without_time(source_ + "/labels_ok/metrics.csv"),
              metrics_without_time(source_ + "/labels_bad/metrics.csv"));
    EXPECT_EQ(metrics_without_time(source_ + "/labels_ok/metrics.csv"),
              metrics_without_time(source_ + "/labels_none/metrics.csv"));
    EXPECT_TRUE(checkpoint_records(a.last_checkpoint) == checkpoint_records(b.last_checkpoint));
    EXPECT_TRUE(checkpoint_records(a.last_checkpoint) == checkpoint_records(n.last_checkpoint));
    EXPECT_GT(metrics_column(source_ + "/labels_ok/metrics.csv", "dts_pos_ps_bbox")[0], 0);  // pseudo-labels were trained on
    fs::remove_all(bad);
    fs::remove_all(none);
}

TEST_F(DtsTrain, DeterministicPerSeed) {
    TrainOptions o = options(source_, source_ + "/seed_a", 1);
    const TrainResult a = train_model(tiny_dts(target_), o);
    o.out_dir = source_ + "/seed_b";
    const TrainResult b = train_model(tiny_dts(target_), o);
    o.out_dir = source_ + "/seed_c";
    o.seed = 667;
    const TrainResult c = train_model(tiny_dts(target_), o);
    EXPECT_EQ(read_file_text(a.last_checkpoint), read_file_text(b.last_checkpoint));
    EXPECT_EQ(metrics_without_time(source_ + "/seed_a/metrics.csv"), metrics_without_time(source_ + "/seed_b/metrics.csv"));
    EXPECT_NE(metrics_without_time(source_ + "/seed_a/metrics.csv"), metrics_without_time(source_ + "/seed_c/metrics.csv"));
}

TEST_F(DtsTrain, ResumesExactlyInsideAnEpoch) {
    const DetectorConfig c = tiny_dts(target_);  // pseudo-labels regenerated at every epoch (interval 1)
    // stopped inside epoch 2, after its pseudo-labels were made
    const auto rec = expect_exact_resume(c, options(source_, ""), source_ + "/full", source_ + "/cut", 4, 6);
    for (const char* k : {"extra/dts/pseudo_label_epoch", "extra/dts/pseudo_label_counts", "extra/dts/pseudo_label_boxes"})
        EXPECT_TRUE(rec.count(k)) << k;
}

TEST_F(DtsTrain, SourceLossIgnoredLabelsAndTotals) {
    DetectorConfig c = tiny_dts(target_);
    c.self_train->src.use_data = true;
    c.self_train->src.use_grad = true;  // ST3D's meaning: False only forwards the source batch
    c.self_train->score_thresh = {0.99};  // nearly every prediction an ignored pseudo-label
    c.self_train->neg_thresh = {0.0};
    validate_config(c);
    const TrainResult r = train_model(c, options(source_, source_ + "/src", 1));
    ASSERT_EQ(r.iterations, 3);
    const std::string m = source_ + "/src/metrics.csv";
    const std::vector<double> loss = metrics_column(m, "loss"), oga = metrics_column(m, "dts_oga"), src = metrics_column(m, "dts_src_loss"),
                              total = metrics_column(m, "dts_loss"), ign = metrics_column(m, "dts_ign_ps_bbox");
    ASSERT_EQ(src.size(), 3u);
    double ignored = 0;
    for (size_t i = 0; i < 3; ++i) {
        EXPECT_TRUE(std::isfinite(total[i]));
        EXPECT_GT(src[i], 0);
        EXPECT_NEAR(total[i], loss[i] + oga[i] + src[i], 1e-4 * (1 + std::abs(total[i])));  // TAR, SRC weights 1
        ignored += ign[i];
    }
    EXPECT_GT(ignored, 0);
    for (double p : metrics_column(m, "dts_pos_ps_bbox")) EXPECT_EQ(p, 0);
}

TEST(DtsMatching, TeacherProposalsMovedIntoTheStudentFrame) {
    // A detector that has learnt a few dense frames under world rotation sees the same cars in the
    // teacher's view and in the student's rotated one; moved into the student's frame, the
    // teacher's proposals overlap the student's (IoU >= 0.5) far more often than left as they are.
    const std::string root = make_root("match", 4, 45, 8, 10);
    const std::vector<std::string> window = {"DATA_CONFIG.POINT_CLOUD_RANGE=0,-12.8,-3,25.6,12.8,1",
                                             "DATA_CONFIG.POINT_FEATURE_ENCODING.used_feature_list=x,y,z",
                                             "DATA_CONFIG.FOV_POINTS_ONLY=False", "OPTIMIZATION.LR=0.01"};
    DetectorConfig plain = load_config(std::string(LSF_SOURCE_DIR) + "/data/cfgs/sim/second_iou_tiny.yaml");
    apply_overrides(plain, window);
    TrainOptions po = options(root, root + "/pre", 60);
    po.step = {};
    const TrainResult pre = train_model(plain, po);
    DetectorConfig c = tiny_dts(root);
    apply_overrides(c, {"MODEL.INTER_GRAPH_THRESHOLD=0.5", "DATA_CONFIG_TAR.DATA_AUGMENTOR.AUG_CONFIG_LIST.2.WORLD_ROT_ANGLE=[-0.78,0.78]"});
    validate_config(c);
    double matched[2] = {0, 0};
    for (int mapped : {0, 1}) {
        DtsTrainOptions d;
        d.map_teacher_proposals = mapped;
        TrainOptions o = options(root, root + "/dts" + std::to_string(mapped), 1);
        o.step = dts_step_factory(d);
        o.pretrained_model = pre.last_checkpoint;
        train_model(c, o);
        for (double m : metrics_column(root + "/dts" + std::to_string(mapped) + "/metrics.csv", "dts_matched")) matched[mapped] += m;
    }
    std::printf("OGA pairs at IoU >= 0.5 over 4 steps: teacher proposals moved %g, as they are %g\n", matched[1],
                matched[0]);
    EXPECT_GT(matched[1], 1.5 * matched[0]) << "matched pairs at IoU >= 0.5: moved " << matched[1] << ", as they are "
                                          << matched[0];
    fs::remove_all(root);
}

TEST(DtsConfig, ErrorsNameTheKey) {
    const std::string f = std::string(LSF_SOURCE_DIR) + "/data/cfgs/sim/dts_second_iou.yaml";
    DetectorConfig c = load_config(f);
    validate_config(c);
    EXPECT_EQ(c.data_config_tar->data.data_path, "../data/sim_nuscenes");
    EXPECT_EQ(c.data_config_tar->data.data_augmentor.aug_config_list.size(), 6u);
    EXPECT_EQ(*c.model.mean_teacher.ema_model_alpha, 0.999);
    DetectorConfig p = c;
    p.self_train->prog_aug.enabled = true;
    EXPECT_NE(error_of([&] { validate_config(p); }).find("SELF_TRAIN.PROG_AUG.ENABLED"), std::string::npos);
    DetectorConfig s = c;
    s.self_train.reset();
    EXPECT_NE(error_of([&] { validate_config(s); }).find("SELF_TRAIN"), std::string::npos);
    DetectorConfig g = c;
    g.data_config_tar->data.point_cloud_range[3] = 70.4;
    EXPECT_NE(error_of([&] { validate_config(g); }).find("DATA_CONFIG_TAR.POINT_CLOUD_RANGE"), std::string::npos);
    // strict keys inside DATA_CONFIG_TAR, and --set reaches it
    EXPECT_NE(error_of([&] { apply_overrides(c, {"DATA_CONFIG_TAR.NO_SUCH_KEY=1"}); }).find("NO_SUCH_KEY"),
              std::string::npos);
    apply_overrides(c, {"DATA_CONFIG_TAR.DATA_PATH=/tmp/t"});
    EXPECT_EQ(c.data_config_tar->data.data_path, "/tmp/t");
    // the full-size Waymo -> nuScenes config loads and validates
    const DetectorConfig w = load_config(std::string(LSF_SOURCE_DIR) + "/data/cfgs/waymo/dts_second_iou.yaml");
    validate_config(w);
    EXPECT_EQ(w.data_config_tar->data.shift_coor, (std::vector<double>{0, 0, 1.8}));
    EXPECT_EQ(w.optimization.num_epochs, 15);
    const DetectorConfig sw = load_config(std::string(LSF_SOURCE_DIR) + "/data/cfgs/sim_waymo/dts_second_iou.yaml");
    validate_config(sw);
    EXPECT_EQ(sw.data_config_tar->data.point_cloud_range, sw.data_config.point_cloud_range);
    // a plain config prints no DTS key
    EXPECT_EQ(config_to_yaml(load_config(std::string(LSF_SOURCE_DIR) + "/data/cfgs/sim/second_iou.yaml")).find("EMA_"),
              std::string::npos);
}
