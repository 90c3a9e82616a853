// The shipped DTS config (data/cfgs/sim/dts_second_iou.yaml, docs/dts.md) through the built binary:
// 2 iterations of `lsf train` on a small simulated source (with its gt_sampling database) and an
// unlabelled simulated target named with --set DATA_CONFIG_TAR.DATA_PATH, the network shrunk to
// second_iou_tiny.yaml's size; finite DTS columns, the pseudo-label line in train.log; a missing
// target folder exits 2 naming the key.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "tests/cli_util.h"

namespace fs = std::filesystem;

namespace {

using lsf::test::CmdResult;
using lsf::test::run_lsf;

const std::string kCfg = std::string(LSF_SOURCE_DIR) + "/data/cfgs/sim/dts_second_iou.yaml";
const std::string kTiny =
    " --set DATA_CONFIG.POINT_CLOUD_RANGE=0,-12.8,-3,25.6,12.8,1 --set DATA_CONFIG_TAR.POINT_CLOUD_RANGE=0,-12.8,-3,25.6,12.8,1"
    " --set MODEL.BACKBONE_3D.NUM_FILTERS=4,8,16,16,32"
    " --set MODEL.MAP_TO_BEV.NUM_BEV_FEATURES=64 --set MODEL.BACKBONE_2D.LAYER_NUMS=1,1"
    " --set MODEL.BACKBONE_2D.NUM_FILTERS=32,64 --set MODEL.BACKBONE_2D.NUM_UPSAMPLE_FILTERS=64,64"
    " --set MODEL.ROI_HEAD.SHARED_FC=64,64 --set MODEL.ROI_HEAD.IOU_FC=64,64"
    " --set MODEL.ROI_HEAD.ROI_GRID_POOL.IN_CHANNEL=128 --set OPTIMIZATION.BATCH_SIZE_PER_GPU=1";

class DtsCli : public ::testing::Test {
protected:
    static std::string tmp_;
    static void SetUpTestSuite() {
        char name[48];
        std::snprintf(name, sizeof name, "lsf_test_dts_%010d", int(getpid()));
        tmp_ = (fs::temp_directory_path() / name).string();
        for (const char* d : {"/src", "/tgt"}) {
            fs::create_directories(tmp_ + d);
            const CmdResult r = lsf::test::simulate_profile(tmp_ + d, lsf::test::kSmallProfile, 4, 0);
            ASSERT_EQ(r.code, 0) << r.out;
        }
        const CmdResult r = run_lsf("gt-database " + tmp_ + "/src/sim");
        ASSERT_EQ(r.code, 0) << r.out;
    }
    static void TearDownTestSuite() { fs::remove_all(tmp_); }
};
std::string DtsCli::tmp_;

}  // namespace

TEST_F(DtsCli, ShippedConfigTrainsTwoIterations) {
    const std::string out = tmp_ + "/run";
    const CmdResult r = run_lsf("train --cfg " + kCfg + " --data " + tmp_ + "/src/sim --out " + out +
                                " --set DATA_CONFIG_TAR.DATA_PATH=" + tmp_ + "/tgt/sim --set SELF_TRAIN.SCORE_THRESH=0.3" +
                                " --epochs 1 --max-iters 2 --no-progress" + kTiny);
    ASSERT_EQ(r.code, 0) << r.out;
    std::ifstream f(out + "/metrics.csv");
    std::string header, line, cell;
    std::getline(f, header);
    for (const char* c : {"loss", "dts_oga", "dts_loss", "dts_matched", "dts_pos_ps_bbox"})
        EXPECT_NE(header.find(c), std::string::npos) << c << " in " << header;
    EXPECT_EQ(header.find("dts_src_loss"), std::string::npos);  // SELF_TRAIN.SRC.USE_DATA False, as DTS
    int rows = 0;
    while (std::getline(f, line)) {
        ++rows;
        std::stringstream ls(line);
        for (int k = 0; std::getline(ls, cell, ','); ++k) EXPECT_TRUE(std::isfinite(std::stod(cell))) << line;
    }
    EXPECT_EQ(rows, 2);
    std::ifstream log(out + "/train.log");
    const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("DTS epoch 1: pseudo-labels from the teacher on 4 target frames"), std::string::npos) << text;
}

TEST_F(DtsCli, MissingTargetFolderNamesTheKey) {
    const CmdResult r = run_lsf("train --cfg " + kCfg + " --data " + tmp_ + "/src/sim --out " + tmp_ + "/run_missing" +
                                " --set DATA_CONFIG_TAR.DATA_PATH=" + tmp_ + "/no_such_target --max-iters 1 --no-progress" +
                                kTiny);
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find("DATA_CONFIG_TAR.DATA_PATH"), std::string::npos) << r.out;
}
