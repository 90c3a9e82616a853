// The two demo scripts of the README (`make demo` = tools/demo.sh, `make demo-single` =
// tools/demo_single_domain.sh) run end to end at toy size through their size settings, so each
// keeps doing what its header says: the cross-sensor script writes the plan's tables and both
// models' side-by-side pictures, the single-domain one trains, tests and renders one kitti-like run.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "lib/io/io_util.h"
#include "tests/cli_util.h"

namespace fs = std::filesystem;

namespace {

const std::string kTools = std::string(LSF_SOURCE_DIR) + "/tools/";

std::string tmp_dir(const std::string& name) { return lsf::test::fresh_tmp_dir("demo_" + name); }

int count_png(const std::string& dir) {
    int n = 0;
    if (!fs::is_directory(dir)) return 0;
    for (const auto& e : fs::directory_iterator(dir))
        if (e.path().extension() == ".png") ++n;
    return n;
}

}  // namespace

TEST(DemoScripts, SingleDomainTrainsTestsAndRenders) {
    const std::string d = tmp_dir("single");
    const std::string env = "DEMO_TRAIN_FRAMES=3 DEMO_VAL_FRAMES=2 DEMO_EPOCHS=1 DEMO_CFG=" + lsf::test::kTinyCfg + " ";
    const lsf::test::CmdResult r =
        lsf::test::run_shell(env + "bash " + kTools + "demo_single_domain.sh " + LSF_BIN + " " + d + "/out");
    ASSERT_EQ(r.code, 0) << r.out;
    // Its own steps, not the cross-sensor plan's.
    EXPECT_NE(r.out.find("== 1/3 simulate: 3 train + 2 val kitti-like frames"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("experiment"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("demo finished in "), std::string::npos) << r.out;
    EXPECT_TRUE(fs::exists(d + "/out/sim_kitti_3_2/lsf_gt_database_train.bin"));
    EXPECT_TRUE(fs::exists(d + "/out/run_second_iou_tiny_3x1/ckpt/checkpoint_epoch_1.lsf"));
    EXPECT_TRUE(fs::exists(d + "/out/run_second_iou_tiny_3x1/eval_metrics.csv"));
    const std::string result = lsf::read_file_text(d + "/out/test/result.txt");
    EXPECT_NE(result.find("Car AP@0.70"), std::string::npos) << result;
    EXPECT_EQ(count_png(d + "/out/test/bev"), 2);  // --render 4 of the 2 validation frames

    // Re-running resumes: the data and the finished run are reused.
    const lsf::test::CmdResult again =
        lsf::test::run_shell(env + "bash " + kTools + "demo_single_domain.sh " + LSF_BIN + " " + d + "/out");
    ASSERT_EQ(again.code, 0) << again.out;
    EXPECT_NE(again.out.find("(already there)"), std::string::npos) << again.out;
    fs::remove_all(d);
}

TEST(DemoScripts, CrossSensorRunsThePlanAndDrawsBothModels) {
    const std::string d = tmp_dir("cross");
    std::ofstream(d + "/small.yaml") << lsf::test::kSmallProfile;
    const std::string no_aug =
        "SET: ['DATA_CONFIG.DATA_AUGMENTOR.DISABLE_AUG_LIST=gt_sampling,random_world_flip,"
        "random_world_rotation,random_world_scaling']";
    // The domain and row names the script draws from: source waymo, targets kitti and nuscenes,
    // rows source_only and ours.
    std::ofstream(d + "/plan.yaml")
        << "NAME: tiny_demo\nSOURCE: waymo\nTARGETS: [kitti, nuscenes]\nEVAL_SOURCE: true\n"
           "BASELINE: source_only\n"
           "DOMAINS:\n"
           "  waymo: {PROFILE: small.yaml, FRAMES: 3, VAL_FRAMES: 1, SEED: 3, DIFFICULTY: overall}\n"
           "  kitti: {PROFILE: small.yaml, FRAMES: 0, VAL_FRAMES: 2, SEED: 4, DIFFICULTY: overall}\n"
           "  nuscenes: {PROFILE: small.yaml, FRAMES: 0, VAL_FRAMES: 2, SEED: 5, DIFFICULTY: overall}\n"
           "MODELS:\n"
           "  - NAME: source_only\n"
           "    LABEL: Source Only\n"
           "    STAGES: [{NAME: train, CFG: cfgs/sim/second_iou_tiny.yaml, EPOCHS: 1, " + no_aug + "}]\n"
           "  - NAME: ours\n"
           "    LABEL: Ours\n"
           "    STAGES: [{NAME: train, CFG: cfgs/sim/second_iou_tiny.yaml, EPOCHS: 1, PRETRAINED: source_only, " +
               no_aug + "}]\n";
    const lsf::test::CmdResult r = lsf::test::run_shell("DEMO_PLAN=" + d + "/plan.yaml bash " + kTools + "demo.sh " +
                                                        LSF_BIN + " " + d + "/out");
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("| Source Only |"), std::string::npos) << r.out;  // the table is printed
    EXPECT_NE(r.out.find("| Ours |"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("demo finished in "), std::string::npos) << r.out;
    EXPECT_TRUE(fs::exists(d + "/out/tables.json"));
    EXPECT_TRUE(fs::exists(d + "/out/bars.png"));
    EXPECT_EQ(count_png(d + "/out/bev"), 4);  // 2 frames of each target, both models side by side
    fs::remove_all(d);
}
