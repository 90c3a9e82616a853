// Smoke runs of the shipped baseline and LSF ablation configs (data/cfgs/sim/, docs/configs.md
// "Baselines") through the built binary: 2 iterations of `lsf train` each, data pipeline as shipped,
// the network shrunk to second_iou_tiny.yaml's size and batch 1 (a third of the time), on 4 small
// simulated frames with their gt_sampling database. Each run must finish with 2 finite
// metrics rows, and the first iteration's loss must differ from the source-only run's on the same
// seed (the config's augmentation reached the data). LSF with PV-RCNN: stage 1, then stage 2 with FCA
// and GERA, the network shrunk likewise.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "tests/cli_util.h"
#include "tests/run_util.h"

namespace fs = std::filesystem;

namespace {

using lsf::test::CmdResult;
using lsf::test::run_lsf;

const std::string kCfgs = std::string(LSF_SOURCE_DIR) + "/data/cfgs/sim/";
// second_iou_tiny.yaml's window and network.
const std::string kTiny =
    " --set DATA_CONFIG.POINT_CLOUD_RANGE=0,-12.8,-3,25.6,12.8,1 --set MODEL.BACKBONE_3D.NUM_FILTERS=4,8,16,16,32"
    " --set MODEL.MAP_TO_BEV.NUM_BEV_FEATURES=64 --set MODEL.BACKBONE_2D.LAYER_NUMS=1,1"
    " --set MODEL.BACKBONE_2D.NUM_FILTERS=32,64 --set MODEL.BACKBONE_2D.NUM_UPSAMPLE_FILTERS=64,64"
    " --set MODEL.ROI_HEAD.SHARED_FC=64,64 --set MODEL.ROI_HEAD.IOU_FC=64,64"
    " --set MODEL.ROI_HEAD.ROI_GRID_POOL.IN_CHANNEL=128 --set OPTIMIZATION.BATCH_SIZE_PER_GPU=1";

// sim/pv_rcnn.yaml shrunk alike (its 3-D channels, which its SA widths match; 256 keypoints, 16 ROIs).
const std::string kTinyPv =
    " --set DATA_CONFIG.POINT_CLOUD_RANGE=0,-12.8,-3,25.6,12.8,1 --set MODEL.BACKBONE_2D.LAYER_NUMS=1,1"
    " --set MODEL.BACKBONE_2D.NUM_FILTERS=32,64 --set MODEL.BACKBONE_2D.NUM_UPSAMPLE_FILTERS=64,64"
    " --set MODEL.PFE.NUM_KEYPOINTS=256 --set MODEL.ROI_HEAD.TARGET_CONFIG.ROI_PER_IMAGE=16"
    " --set MODEL.ROI_HEAD.SHARED_FC=64,64 --set OPTIMIZATION.BATCH_SIZE_PER_GPU=1";

class BaselineCli : public ::testing::Test {
protected:
    static std::string tmp_, data_;
    static void SetUpTestSuite() {
        char name[48];
        std::snprintf(name, sizeof name, "lsf_test_baselines_%010d", int(getpid()));
        tmp_ = (fs::temp_directory_path() / name).string();
        fs::create_directories(tmp_);
        data_ = tmp_ + "/sim";
        CmdResult r = lsf::test::simulate_profile(tmp_, lsf::test::kSmallProfile, 4, 0);
        ASSERT_EQ(r.code, 0) << r.out;
        r = run_lsf("gt-database " + data_);
        ASSERT_EQ(r.code, 0) << r.out;
    }
    static void TearDownTestSuite() { fs::remove_all(tmp_); }

    // 2 iterations of `cfg` (a file of data/cfgs/sim/) into tmp_/run, shrunk by `tiny`; returns the loss column.
    static std::vector<double> train(const std::string& cfg, const std::string& run, const std::string& extra = "",
                                     const std::string& tiny = kTiny) {
        const CmdResult r = run_lsf("train --cfg " + kCfgs + cfg + " --data " + data_ + " --out " + tmp_ + "/" + run +
                                    " --epochs 1 --max-iters 2 --no-progress" + tiny + extra);
        EXPECT_EQ(r.code, 0) << r.out;
        const std::vector<double> loss = lsf::test::metrics_column(tmp_ + "/" + run + "/metrics.csv", "loss");
        EXPECT_EQ(loss.size(), 2u) << cfg;
        for (double l : loss) EXPECT_TRUE(std::isfinite(l)) << cfg;
        return loss;
    }
};
std::string BaselineCli::tmp_, BaselineCli::data_;

}  // namespace

TEST_F(BaselineCli, EachBaselineConfigTrains) {
    const std::vector<double> source = train("second_iou.yaml", "source_only");
    ASSERT_FALSE(source.empty());
    for (const char* c : {"second_iou_ros", "second_iou_sn", "second_iou_rbrs", "second_iou_pa_aug"}) {
        SCOPED_TRACE(c);
        const std::vector<double> loss = train(std::string(c) + ".yaml", c);
        ASSERT_FALSE(loss.empty());
        EXPECT_NE(loss[0], source[0]);
    }
}

TEST_F(BaselineCli, LsfAblationConfigsTrain) {
    // The small sensor has 32 beams: candidates 32 and 16^ instead of KITTI's five.
    const std::string cands = " --set LSF.CANDIDATES=32,16^";
    train("lsf_second_iou_bds.yaml", "bds", cands);
    train("lsf_second_iou_bds_cbs.yaml", "bds_cbs", cands);
    const std::string s1 = tmp_ + "/bds_cbs/ckpt/checkpoint_epoch_1_iter_2.lsf";
    ASSERT_TRUE(fs::exists(s1));
    for (const char* c : {"lsf_second_iou_fca", "lsf_second_iou_gera"})
        train(std::string(c) + ".yaml", c, cands + " --teacher " + s1 + " --pretrained_model " + s1);
}

// LSF with PV-RCNN: stage 1 (CBS, L_det alone), then stage 2 from it (frozen teacher, FCA + 5 GERA
// on the RoI-grid head's embeddings of the shared ROIs), 2 iterations each.
TEST_F(BaselineCli, LsfPvRcnnStagesTrain) {
    const std::string cands = " --set LSF.CANDIDATES=32,16^";
    train("lsf_pv_rcnn_stage1.yaml", "pv_s1", cands, kTinyPv);
    const std::string s1 = tmp_ + "/pv_s1/ckpt/checkpoint_epoch_1_iter_2.lsf";
    ASSERT_TRUE(fs::exists(s1));
    train("lsf_pv_rcnn_stage2.yaml", "pv_s2", cands + " --teacher " + s1 + " --pretrained_model " + s1, kTinyPv);
    const std::string m = tmp_ + "/pv_s2/metrics.csv";
    const std::vector<double> loss = lsf::test::metrics_column(m, "loss"), fca = lsf::test::metrics_column(m, "lsf_fca"), gera = lsf::test::metrics_column(m, "lsf_gera"),
                              total = lsf::test::metrics_column(m, "lsf_loss"), point = lsf::test::metrics_column(m, "point_loss_cls");
    ASSERT_EQ(gera.size(), 2u);
    ASSERT_EQ(fca.size(), 2u);
    ASSERT_EQ(total.size(), 2u);
    ASSERT_EQ(point.size(), 2u);
    for (size_t i = 0; i < 2; ++i) {
        EXPECT_GT(gera[i], 0.0);
        EXPECT_GT(fca[i], 0.0);
        EXPECT_NEAR(total[i], loss[i] + fca[i] + 5 * gera[i], 1e-4 * (1 + std::fabs(total[i])));
    }
}
