// What used to go silently or obscurely wrong in training: a huge learning rate ends in the
// divergence stop (DivergedError, "training stopped: ... at epoch E iteration I") instead of
// "ProposalTargetLayer: no ROIs to sample"; NaN proposals and all-NaN IoUs are divergence, not a
// sampling error; a frame with no point in range is replaced (named once) instead of aborting in
// BatchNorm; a point with intensity 1e30 is refused naming the file and point (and with
// ON_VIOLATION clip the run trains and its checkpoints hold only finite numbers); the monitor's
// own rules (NaN / exploding loss, non-finite buffers).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "detectors/datasets/dataset.h"
#include "detectors/roi_heads/target_assigner/proposal_target_layer.h"
#include "detectors/train_utils/divergence.h"
#include "detectors/train_utils/train_utils.h"
#include "lib/io/kitti.h"
#include "nn/checkpoint.h"
#include "nn/layers.h"
#include "tests/detectors/sim_fixture.h"

using namespace lsf;
using namespace lsf::det;
using namespace lsf::det::test;
namespace fs = std::filesystem;

namespace {

TrainOptions run_options(const std::string& root, const std::string& run, int epochs) {
    TrainOptions o;
    o.data_root = root;
    o.out_dir = root + "/" + run;
    o.epochs = epochs;
    o.batch_size = 1;
    return o;
}

DetectorConfig tiny_iou() {
    DetectorConfig c = load_config(cfg_path("sim/second_iou_tiny.yaml"));
    apply_overrides(c, {"MODEL.ROI_HEAD.TARGET_CONFIG.ROI_PER_IMAGE=16", "MODEL.ROI_HEAD.NMS_CONFIG.TRAIN.NMS_POST_MAXSIZE=32",
                        "DATA_CONFIG.DATA_AUGMENTOR.DISABLE_AUG_LIST=gt_sampling,random_world_flip,"
                        "random_world_rotation,random_world_scaling"});
    return c;
}

// Rewrites every point of a frame with f(point) (KITTI .bin of the sim root).
template <class F> void edit_points(const std::string& root, const std::string& id, F f) {
    const std::string path = root + "/training/velodyne/" + id + ".bin";
    PointCloud pc = read_kitti_velodyne(path);
    for (int64_t i = 0; i < pc.size(); ++i) f(i, pc.point(i));
    write_kitti_velodyne(path, pc);
}

}  // namespace

TEST(Divergence, HugeLearningRateEndsInTheDivergenceStop) {
    const std::string root = make_sim_root("div_lr", 2);
    for (const char* lr : {"10", "1000"}) {
        DetectorConfig c = tiny_iou();
        apply_overrides(c, {std::string("OPTIMIZATION.LR=") + lr});
        const TrainOptions o = run_options(root, std::string("run_") + lr, 4);
        try {
            train_model(c, o);
            ADD_FAILURE() << "LR " << lr << ": expected the run to diverge";
        } catch (const DivergedError& e) {
            const std::string m = e.what();
            EXPECT_EQ(m.rfind("training stopped: ", 0), 0u) << m;
            EXPECT_NE(m.find(" iteration "), std::string::npos) << m;
            EXPECT_EQ(m.find("no ROIs"), std::string::npos) << m;
        } catch (const Error& e) {
            ADD_FAILURE() << "LR " << lr << ": not the divergence stop: " << e.what();
        }
        // Nothing non-finite was saved: every checkpoint written (if any) loads and is finite.
        for (const auto& f : fs::directory_iterator(o.out_dir + "/ckpt")) {
            const nn::CheckpointData d = nn::checkpoint_read(f.path().string());
            EXPECT_FALSE(nn::find_non_finite(d.tensors).any()) << f.path();
        }
    }
    fs::remove_all(root);
}

TEST(Divergence, NonFiniteProposalsAreDivergenceNotASamplingError) {
    ProposalTargetConfig cfg;
    ProposalTargetLayer layer(cfg);
    Rois r;
    r.batch = 1;
    r.num_rois = 4;
    r.boxes.assign(4 * 7, 1.f);
    r.scores.assign(4, 0.f);
    r.labels.assign(4, 1);
    r.count = {4};
    GtBoxes g;
    g.boxes = {1, 1, 1, 2, 2, 2, 0};
    g.labels = {1};
    Rng rng(1);
    EXPECT_NO_THROW(layer.forward(r, {g}, rng));
    r.boxes[2 * 7 + 3] = std::numeric_limits<float>::infinity();
    EXPECT_THROW(layer.forward(r, {g}, rng), DivergedError);
    // All-NaN IoUs (what the old code reported as "no ROIs to sample").
    const std::vector<float> nan_iou(8, std::nanf(""));
    try {
        layer.subsample(nan_iou, rng);
        ADD_FAILURE() << "expected DivergedError";
    } catch (const DivergedError& e) {
        EXPECT_NE(std::string(e.what()).find("degenerate proposals"), std::string::npos) << e.what();
    }
}

TEST(Divergence, MonitorRules) {
    DivergenceMonitor m(1000);
    m.check_loss(2.0, {{"rpn_loss_cls", 1.5}}, 0, 0, "");
    m.check_loss(1500.0, {}, 0, 1, "");  // 750x the first loss: still training
    try {
        m.check_loss(2500.0, {{"rpn_loss_cls", 1.0}, {"rpn_loss_loc", 2499.0}}, 1, 7, "run/ckpt/checkpoint_epoch_1.lsf");
        ADD_FAILURE() << "expected an exploding-loss stop";
    } catch (const DivergedError& e) {
        const std::string s = e.what();
        EXPECT_EQ(s.rfind("training stopped: the loss is 2500 (rpn_loss_loc 2499), more than 1000x the run's first "
                          "loss 2 at epoch 2 iteration 7", 0), 0u) << s;
        EXPECT_NE(s.find("checkpoint_epoch_1.lsf"), std::string::npos) << s;
    }
    EXPECT_THROW(m.check_loss(std::nan(""), {{"rpn_loss_dir", std::nan("")}}, 0, 3, ""), DivergedError);

    Rng rng(2);
    nn::Sequential net({std::make_shared<nn::Linear>(3, 4, true, rng), std::make_shared<nn::BatchNorm1d>(4)});
    EXPECT_NO_THROW(m.check_state(net, 0, 0, ""));
    for (nn::NamedTensor& t : net.state_dict())
        if (t.name == "1.running_var") t.tensor.data<float>()[1] = std::numeric_limits<float>::infinity();
    try {
        m.check_state(net, 0, 5, "");
        ADD_FAILURE() << "expected a non-finite-buffer stop";
    } catch (const DivergedError& e) {
        EXPECT_NE(std::string(e.what()).find("'1.running_var' holds 1 non-finite value"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("iteration 5"), std::string::npos) << e.what();
    }
}

TEST(EmptyFrame, TrainingReplacesItAndNamesIt) {
    const std::string root = make_sim_root("div_empty", 2);
    edit_points(root, "000001", [](int64_t, float* p) { p[0] -= 300.f; });  // every point behind the range
    DetectorConfig c = tiny_sim_second();
    apply_overrides(c, {"DATA_CONFIG.DATA_AUGMENTOR.DISABLE_AUG_LIST=gt_sampling"});
    DetectionDataset data(c, root, true);
    ::testing::internal::CaptureStderr();
    const FrameData f = data.get_item(1, 5, 0);
    const std::string err = ::testing::internal::GetCapturedStderr();
    EXPECT_GT(f.voxels.num_voxels, 0);  // the replacement: frame 000000
    EXPECT_NE(err.find("training frame 000001"), std::string::npos) << err;
    EXPECT_NE(err.find("no point inside POINT_CLOUD_RANGE"), std::string::npos) << err;
    const FrameData again = data.get_item(1, 5, 0);  // deterministic
    EXPECT_EQ(again.voxels.coords, f.voxels.coords);
    // Batch size 1: the old pipeline aborted here with a BatchNorm message naming no frame.
    try {
        train_model(c, run_options(root, "run", 2));
    } catch (const Error& e) {
        ADD_FAILURE() << e.what();
    }
    DetectionDataset test(c, root, false);
    EXPECT_EQ(test.get_item(1, 0, 0).voxels.num_voxels, 0);  // test time: returned as it is
    fs::remove_all(root);
}

TEST(PoisonedPoint, TrainingRefusesItOrTrainsFiniteWhenClipped) {
    const std::string root = make_sim_root("div_poison", 2);
    edit_points(root, "000000", [](int64_t i, float* p) {
        if (i == 17) p[3] = 1e30f;
    });
    DetectorConfig c = tiny_sim_second();
    apply_overrides(c, {"DATA_CONFIG.DATA_AUGMENTOR.DISABLE_AUG_LIST=gt_sampling"});
    try {
        train_model(c, run_options(root, "run_err", 2));
        ADD_FAILURE() << "expected the poisoned point to be refused";
    } catch (const Error& e) {
        const std::string s = e.what();
        EXPECT_NE(s.find(root + "/training/velodyne/000000.bin: point 17: intensity"), std::string::npos) << s;
    }
    apply_overrides(c, {"DATA_CONFIG.POINT_VALUE_LIMITS.ON_VIOLATION=clip"});
    const TrainResult r = train_model(c, run_options(root, "run_clip", 2));
    const nn::CheckpointData d = nn::checkpoint_read(r.last_checkpoint);
    EXPECT_FALSE(nn::find_non_finite(d.tensors).any()) << nn::find_non_finite(d.tensors).str();
    apply_overrides(c, {"DATA_CONFIG.POINT_VALUE_LIMITS.ON_VIOLATION=ignore"});
    EXPECT_THROW(validate_config(c), Error);
    fs::remove_all(root);
}
