// The overfit check of issue 7 (long: ~2 min on one core, so DISABLED_ by default; run with
// --gtest_also_run_disabled_tests --gtest_filter='*Overfit*'): SECOND-IoU (sim/second_iou_tiny)
// trained 400 iterations on 4 simulated frames must find every car of those frames again in eval
// mode: 3-D AP_R40 (IoU 0.7) on the "hard" set (all difficulties) >= 90. Moderate AP is reported
// but not asserted: with fewer than 40 moderate objects AP_R40 is capped near N/40 (docs/detectors.md).
#include <gtest/gtest.h>

#include <filesystem>

#include "detectors/eval_utils/eval_utils.h"
#include "detectors/train_utils/train_utils.h"
#include "nn/checkpoint.h"
#include "tests/detectors/sim_fixture.h"

using namespace lsf;
using namespace lsf::det;
using namespace lsf::det::test;
namespace fs = std::filesystem;

TEST(Overfit, DISABLED_SecondIouFindsEveryCarOfFourFrames) {
    const fs::path root = fs::temp_directory_path() / ("lsf_det_overfit_" + std::to_string(::getpid()));
    fs::remove_all(root);
    for (const char* d : {"velodyne", "ring", "label_2", "calib", "image_2"}) fs::create_directories(root / "training" / d);
    sim::SimProfile p;
    p.scene.classes = {sim::default_class("Car")};
    p.scene.classes[0].count = {12, 14};
    p.scene.label_max_range = 23;
    p.scene.label_fov_deg = {-28, 28};
    for (int i = 0; i < 4; ++i) sim::write_sim_frame(root.string(), "00000" + std::to_string(i), sim::simulate_frame(p, 3, i));
    DetectorConfig c = load_config(cfg_path("sim/second_iou_tiny.yaml"));
    apply_overrides(c, {"DATA_CONFIG.DATA_AUGMENTOR.DISABLE_AUG_LIST",
                        "random_world_flip,random_world_rotation,random_world_scaling", "OPTIMIZATION.LR", "0.01"});
    TrainOptions o;
    o.data_root = root.string();
    o.out_dir = (root / "run").string();
    o.epochs = 200;
    o.batch_size = 2;
    const TrainResult r = train_model(c, o);
    LoadedDetector l = load_detector(r.last_checkpoint);
    DetectionDataset test(l.cfg, root.string(), false);
    const EvalRun ev = evaluate_detector(*l.det, l.cfg, test, {});
    std::printf("%s", ev.table.c_str());
    const eval::ClassResult& car = ev.result.classes.at(0);
    EXPECT_GE(eval::ap_r40(car.precision[0][eval::k3d][2]), 90.0);
    fs::remove_all(root);
}
