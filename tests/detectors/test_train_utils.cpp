// The training loop on a tiny simulated root: checkpoints per epoch (only the newest kept), the
// metrics CSV, and exact resumption (train 1 epoch, resume to 2 = the uninterrupted 2-epoch run,
// bit for bit; OpenPCDet #586) for SECONDNet and SECONDNetIoU (ROI sampling and dropout RNGs),
// a diverging loss stopping with a clear error, and a checkpoint that rebuilds its detector.
#include <gtest/gtest.h>

#include <filesystem>
#include <cmath>
#include <fstream>

#include "detectors/detector.h"
#include "detectors/train_utils/train_utils.h"
#include "nn/checkpoint.h"
#include "tests/detectors/sim_fixture.h"

using namespace lsf;
using namespace lsf::det;
using namespace lsf::det::test;
namespace fs = std::filesystem;

namespace {

std::vector<float> weights_of(const std::string& ckpt) {
    nn::CheckpointData d = nn::checkpoint_read(ckpt);
    std::vector<float> w;
    for (const auto& t : d.tensors)
        if (t.name.rfind("model_state/", 0) == 0 && t.tensor.dtype() == DType::f32) {
            const auto v = t.tensor.to_vector<float>();
            w.insert(w.end(), v.begin(), v.end());
        }
    return w;
}

void check_resume_is_exact(const DetectorConfig& c, const std::string& root, const std::string& tag) {
    const std::string a = root + "/run_" + tag + "_a", b = root + "/run_" + tag + "_b";
    TrainOptions o;
    o.data_root = root;
    o.epochs = 2;
    o.batch_size = 1;
    o.keep_last = 1;
    o.out_dir = a;
    int iters = 0;
    TrainResult full = train_model(c, o, [&](const IterReport& r) {
        ++iters;
        EXPECT_GT(r.lr, 0.0);
        EXPECT_TRUE(std::isfinite(r.grad_norm));
    });
    EXPECT_EQ(iters, 4);  // 2 frames x 2 epochs at batch 1
    EXPECT_EQ(full.epochs_done, 2);
    EXPECT_TRUE(fs::exists(a + "/ckpt/checkpoint_epoch_2.lsf"));
    EXPECT_FALSE(fs::exists(a + "/ckpt/checkpoint_epoch_1.lsf"));  // keep_last = 1
    std::ifstream csv(a + "/metrics.csv");
    std::string line;
    int rows = 0;
    std::getline(csv, line);
    EXPECT_NE(line.find("rpn_loss_cls"), std::string::npos) << line;
    while (std::getline(csv, line)) ++rows;
    EXPECT_EQ(rows, 4);

    o.out_dir = b;
    o.max_iters = 2;  // "interrupted" after the first epoch's checkpoint
    train_model(c, o);
    EXPECT_TRUE(fs::exists(b + "/ckpt/checkpoint_epoch_1.lsf"));
    o.max_iters = -1;
    o.resume = true;
    TrainResult resumed = train_model(c, o);
    EXPECT_EQ(resumed.iterations, 4);
    EXPECT_EQ(weights_of(full.last_checkpoint), weights_of(resumed.last_checkpoint));
    EXPECT_DOUBLE_EQ(full.last_loss, resumed.last_loss);
}

}  // namespace

TEST(TrainUtils, SecondCheckpointsAndExactResume) {
    const std::string root = make_sim_root("train");
    check_resume_is_exact(tiny_sim_second(), root, "second");
    fs::remove_all(root);
}

TEST(TrainUtils, SecondIouExactResume) {
    const std::string root = make_sim_root("train_iou");
    DetectorConfig c = load_config(cfg_path("sim/second_iou_tiny.yaml"));
    apply_overrides(c, {"MODEL.ROI_HEAD.TARGET_CONFIG.ROI_PER_IMAGE=16", "MODEL.ROI_HEAD.NMS_CONFIG.TRAIN.NMS_POST_MAXSIZE=32"});
    check_resume_is_exact(c, root, "iou");
    fs::remove_all(root);
}

TEST(TrainUtils, DivergingLossStopsWithAClearError) {
    const std::string root = make_sim_root("train_nan");
    DetectorConfig c = tiny_sim_second();
    apply_overrides(c, {"OPTIMIZATION.LR=1e30"});
    TrainOptions o;
    o.data_root = root;
    o.out_dir = root + "/run";
    o.epochs = 3;
    o.batch_size = 1;
    try {
        train_model(c, o);
        FAIL() << "expected the loss to diverge";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("training stopped: the loss is"), std::string::npos) << e.what();
    }
    fs::remove_all(root);
}

TEST(TrainUtils, CheckpointCarriesItsConfig) {
    const std::string root = make_sim_root("train_load");
    TrainOptions o;
    o.data_root = root;
    o.out_dir = root + "/run";
    o.epochs = 2;
    o.batch_size = 1;
    const TrainResult r = train_model(tiny_sim_second(), o);
    LoadedDetector l = load_detector(r.last_checkpoint);
    EXPECT_EQ(l.cfg.model.backbone_3d.num_filters, (std::vector<int>{4, 8, 16, 16, 32}));
    EXPECT_FALSE(l.det->module().is_training());
    DetectionDataset test(l.cfg, root, false);
    Batch b;
    b.frames.push_back(test.get_item(0, 0, 0));
    EXPECT_EQ(l.det->predict(b).size(), 1u);
    l.det->module().train();
    EXPECT_THROW(l.det->predict(b), Error);
    fs::remove_all(root);
}
