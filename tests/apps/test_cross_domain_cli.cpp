// The cross-domain evaluation through the built binary (docs/eval.md, cross-domain protocol): a
// tiny SECOND-IoU trained on 4 small simulated frames is evaluated by `lsf test` with the target
// domain's settings given as --set overrides of the checkpoint's config: the FOV prediction filter
// (the filtered result files are exactly the unfiltered lines whose centre projects into the image
// with 5 px to spare, and `lsf detect` filters alike), SHIFT_COOR + EVAL_MODE overall + the test-time anchor of the →KITTI protocol
// (eval.json's protocol and reported values, one value in every difficulty column, `lsf eval
// --eval-mode overall` on the same files agreeing), a --target-cfg file (model keys kept, --set
// winning over it), TEST.EVAL_IN_RANGE (the same APs as `lsf eval` on the in-range lines), and bad
// values refused.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "lib/core/check.h"
#include "lib/geometry/transforms.h"
#include "lib/io/io_util.h"
#include "lib/io/kitti.h"
#include "lib/io/kitti_dataset.h"
#include "tests/cli_util.h"

namespace fs = std::filesystem;
using lsf::test::CmdResult;
using lsf::test::run_lsf;

namespace {

class CrossDomainCli : public ::testing::Test {
protected:
    static std::string tmp_, data_, ckpt_;
    static void SetUpTestSuite() {
        tmp_ = (fs::temp_directory_path() / ("lsf_test_xdomain_" + std::to_string(getpid()))).string();
        fs::create_directories(tmp_);
        data_ = tmp_ + "/sim";
        const CmdResult s = lsf::test::simulate_profile(tmp_, lsf::test::kSmallProfile, 4, 0);
        ASSERT_EQ(s.code, 0) << s.out;
        const CmdResult t = run_lsf(lsf::test::tiny_train_args(data_, tmp_ + "/run") + " --epochs 4");
        ASSERT_EQ(t.code, 0) << t.out;
        ckpt_ = tmp_ + "/run/ckpt/checkpoint_epoch_4.lsf";
    }
    static void TearDownTestSuite() { fs::remove_all(tmp_); }
    // `lsf test` of the checkpoint on the 4 frames into OUT; every box kept (SCORE_THRESH 0, so an
    // undertrained model still has detections everywhere in its window) and the whole window fed
    // to the network (no camera-FOV crop), as for a 360-degree target.
    static CmdResult test(const std::string& out, const std::string& extra) {
        return run_lsf("test --ckpt " + ckpt_ + " --data " + data_ + " --split train --out " + tmp_ + "/" + out +
                       " --no-progress --set MODEL.POST_PROCESSING.SCORE_THRESH=0.0"
                       " --set DATA_CONFIG.FOV_POINTS_ONLY=False" + extra);
    }
    static std::string results(const std::string& out, const std::string& id) {
        return tmp_ + "/" + out + "/final_result/data/" + id + ".txt";
    }
};
std::string CrossDomainCli::tmp_, CrossDomainCli::data_, CrossDomainCli::ckpt_;

const char* const kIds[4] = {"000000", "000001", "000002", "000003"};

// Does the box centre of a result line (camera frame, bottom centre + h/2 up) project into the
// image with the margin (ST3D get_fov_flag)?
bool centre_inside(const lsf::KittiObject& o, const lsf::Calib& c, int w, int h, double margin) {
    const lsf::Vec3 uvd = lsf::rect_to_image({o.box.x, o.box.y - o.box.h / 2, o.box.z}, c);
    return uvd[2] >= 0 && uvd[0] >= -margin && uvd[0] < w + margin && uvd[1] >= -margin && uvd[1] < h + margin;
}

// The filtered result folder holds exactly the unfiltered lines whose centre is inside (per frame,
// in order); counts the lines kept and dropped.
void expect_fov_filtered(const std::string& root, const std::vector<std::string>& ids, const std::string& base_dir,
                         const std::string& filt_dir, size_t* kept, size_t* outside) {
    for (const std::string& id : ids) {
        const lsf::Calib c = lsf::read_kitti_calib(root + "/training/calib/" + id + ".txt");
        const std::array<int, 2> wh = lsf::read_png_size(root + "/training/image_2/" + id + ".png");
        const std::vector<std::string> all = lsf::split_lines(lsf::read_file_text(base_dir + "/" + id + ".txt"));
        const std::vector<lsf::KittiObject> objs = lsf::read_kitti_result(base_dir + "/" + id + ".txt");
        ASSERT_EQ(all.size(), objs.size());
        std::string want;
        for (size_t i = 0; i < objs.size(); ++i) {
            if (centre_inside(objs[i], c, wh[0], wh[1], 5.0)) {
                want += all[i] + "\n";
                ++*kept;
            } else {
                ++*outside;
            }
        }
        EXPECT_EQ(lsf::read_file_text(filt_dir + "/" + id + ".txt"), want) << id;
    }
}

}  // namespace

TEST_F(CrossDomainCli, FovFilterKeepsExactlyTheLinesWhoseCentreIsInTheImage) {
    const CmdResult base = test("base", ""), filt = test("filt", " --set DATA_CONFIG.TEST.BOX_FILTER.FOV_FILTER=True");
    ASSERT_EQ(base.code, 0) << base.out;
    ASSERT_EQ(filt.code, 0) << filt.out;
    size_t outside = 0, kept = 0;
    expect_fov_filtered(data_, {kIds, kIds + 4}, tmp_ + "/base/final_result/data", tmp_ + "/filt/final_result/data",
                        &kept, &outside);
    EXPECT_GT(outside, 0u) << "premise: the 25.6 m window reaches beyond the camera's field of view";
    EXPECT_GT(kept, 0u);
    // `lsf detect` applies the same filter: its result file equals `lsf test`'s, frame by frame.
    for (const char* id : kIds) {
        const std::array<int, 2> wh = lsf::read_png_size(data_ + "/training/image_2/" + id + ".png");
        const std::string out = tmp_ + "/filt_detect_" + id + ".txt";
        const CmdResult d = run_lsf("detect --ckpt " + ckpt_ + " --points " + data_ + "/training/velodyne/" + id +
                                    ".bin --calib " + data_ + "/training/calib/" + id + ".txt --image-size " +
                                    std::to_string(wh[0]) + "," + std::to_string(wh[1]) + " --out " + out +
                                    " --set MODEL.POST_PROCESSING.SCORE_THRESH=0.0 --set DATA_CONFIG.FOV_POINTS_ONLY=False"
                                    " --set DATA_CONFIG.TEST.BOX_FILTER.FOV_FILTER=True");
        ASSERT_EQ(d.code, 0) << d.out;
        EXPECT_EQ(lsf::read_file_text(out), lsf::read_file_text(results("filt", id))) << id;
    }
}

// Real KITTI frames (LSF_REAL_DATA_DIR) as the target, with the shipped Waymo -> KITTI target file:
// the same commands run on real calibrations and image sizes, and the filter holds there too.
TEST_F(CrossDomainCli, RealKittiTargetWithTheShippedTargetFile) {
    const std::string real = std::string(LSF_REAL_DATA_DIR) + "/kitti_openpcdet_pr653";
    if (!fs::exists(real + "/training/velodyne/000000.bin")) GTEST_SKIP() << "real data not found at " << real;
    const std::string tgt = std::string(LSF_SOURCE_DIR) + "/data/cfgs/dataset_targets/kitti_from_waymo.yaml";
    auto run = [&](const std::string& out, const std::string& extra) {
        return run_lsf("test --ckpt " + ckpt_ + " --data " + real + " --split all --out " + tmp_ + "/" + out +
                       " --no-progress --target-cfg " + tgt + " --set MODEL.POST_PROCESSING.SCORE_THRESH=0.0" + extra);
    };
    const CmdResult filt = run("real_filt", ""),
                    base = run("real_base", " --set DATA_CONFIG.TEST.BOX_FILTER.FOV_FILTER=False");
    ASSERT_EQ(filt.code, 0) << filt.out;
    ASSERT_EQ(base.code, 0) << base.out;
    EXPECT_NE(filt.out.find("Car AP_R40@0.70 moderate"), std::string::npos) << filt.out;
    const std::string js = lsf::read_file_text(tmp_ + "/real_filt/eval.json");
    EXPECT_NE(js.find("\"shift_coor\": [0, 0, 1.6]"), std::string::npos) << js;
    EXPECT_NE(js.find("\"frames\": 6"), std::string::npos) << js;
    size_t kept = 0, outside = 0;
    std::vector<std::string> ids;
    for (int i = 0; i < 6; ++i) ids.push_back("00000" + std::to_string(i));
    expect_fov_filtered(real, ids, tmp_ + "/real_base/final_result/data", tmp_ + "/real_filt/final_result/data",
                        &kept, &outside);
    std::printf("real KITTI target: %zu detections kept by the FOV filter, %zu dropped\n", kept, outside);
}

TEST_F(CrossDomainCli, ShiftOverallModeAndTestTimeAnchorFromTheCommandLine) {
    const std::string set = " --set DATA_CONFIG.SHIFT_COOR=[0,0,1.6] --set DATA_CONFIG.EVAL_MODE=overall"
                            " --set MODEL.DENSE_HEAD.ANCHOR_GENERATOR_CONFIG.0.anchor_sizes=[[4.2,2.0,1.6]]";
    const CmdResult base = test("base2", ""), x = test("cross", set);
    ASSERT_EQ(base.code, 0) << base.out;
    ASSERT_EQ(x.code, 0) << x.out;
    EXPECT_NE(x.out.find("Car AP_R40@0.70 overall"), std::string::npos) << x.out;
    EXPECT_NE(base.out.find("Car AP_R40@0.70 moderate"), std::string::npos) << base.out;
    const std::string js = lsf::read_file_text(tmp_ + "/cross/eval.json");
    EXPECT_NE(js.find("\"eval_mode\": \"overall\""), std::string::npos) << js;
    EXPECT_NE(js.find("\"shift_coor\": [0, 0, 1.6]"), std::string::npos) << js;
    EXPECT_NE(js.find("\"anchor_sizes\": [[4.2, 2, 1.6]]"), std::string::npos) << js;
    EXPECT_NE(js.find("\"fov_points_only\": false"), std::string::npos) << js;
    EXPECT_NE(js.find("\"reported\": {\"Car\": {"), std::string::npos) << js;
    // one value in every column: "easy": v, "moderate": v, "hard": v for bev and 3d
    for (const char* m : {"\"bev\": {\"easy\": ", "\"3d\": {\"easy\": "}) {
        const size_t p = js.find(m);
        ASSERT_NE(p, std::string::npos) << js;
        double e = -1, mo = -2, h = -3;
        ASSERT_EQ(std::sscanf(js.c_str() + p + std::string(m).size(), "%lf, \"moderate\": %lf, \"hard\": %lf", &e, &mo, &h),
                  3);
        EXPECT_EQ(e, mo);
        EXPECT_EQ(mo, h);
    }
    EXPECT_NE(lsf::read_file_text(tmp_ + "/base2/eval.json").find("\"eval_mode\": \"kitti\""), std::string::npos);
    // The overrides reached the loaded checkpoint's model: other network input and anchors, other boxes.
    EXPECT_NE(lsf::read_file_text(results("cross", "000000")), lsf::read_file_text(results("base2", "000000")));

    // `lsf eval --eval-mode overall` on the same label and result folders reports the same values.
    const CmdResult ev = run_lsf("eval --labels " + data_ + "/training/label_2 --results " + tmp_ +
                                 "/cross/final_result/data --frames " + data_ + "/ImageSets/train.txt --classes Car"
                                 " --eval-mode overall --json " + tmp_ + "/cross_eval.json");
    ASSERT_EQ(ev.code, 0) << ev.out;
    const std::string ej = lsf::read_file_text(tmp_ + "/cross_eval.json");
    const size_t a = js.find("\"reported\""), b = ej.find("\"reported\"");
    ASSERT_NE(b, std::string::npos) << ej;
    EXPECT_EQ(ej.substr(b), js.substr(a));
    EXPECT_NE(ev.out.find("Car AP_R40@0.70 overall"), std::string::npos) << ev.out;
}

TEST_F(CrossDomainCli, BadValuesAreRefused) {
    const CmdResult m = test("bad1", " --set DATA_CONFIG.EVAL_MODE=waymo");
    EXPECT_EQ(m.code, 2) << m.out;
    EXPECT_NE(m.out.find("EVAL_MODE"), std::string::npos) << m.out;
    const CmdResult s = test("bad2", " --set DATA_CONFIG.SHIFT_COOR=[0,1.6]");
    EXPECT_EQ(s.code, 2) << s.out;
    EXPECT_NE(s.out.find("SHIFT_COOR"), std::string::npos) << s.out;
    const CmdResult e = run_lsf("eval --labels " + data_ + "/training/label_2 --results " + data_ +
                                "/training/label_2 --eval-mode waymo");
    EXPECT_NE(e.code, 0);
    EXPECT_NE(e.out.find("--eval-mode"), std::string::npos) << e.out;
}

TEST_F(CrossDomainCli, TargetCfgFileAppliesItsKeysAndKeepsTheModelsRange) {
    const std::string f = tmp_ + "/target.yaml";
    std::ofstream(f) << "POINT_CLOUD_RANGE: [0, -40, -3, 70.4, 40, 1]\n"
                        "SHIFT_COOR: [0.0, 0.0, 1.8]\n"
                        "EVAL_MODE: overall\n"
                        "TEST:\n"
                        "    BOX_FILTER: {FOV_FILTER: True}\n";
    const CmdResult r = test("tcfg", " --target-cfg " + f + " --set DATA_CONFIG.EVAL_MODE=kitti");
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("--target-cfg: POINT_CLOUD_RANGE kept from the model"), std::string::npos) << r.out;
    const std::string js = lsf::read_file_text(tmp_ + "/tcfg/eval.json");
    EXPECT_NE(js.find("\"shift_coor\": [0, 0, 1.8]"), std::string::npos) << js;
    EXPECT_NE(js.find("\"fov_filter\": true"), std::string::npos) << js;
    EXPECT_NE(js.find("\"eval_mode\": \"kitti\""), std::string::npos) << js;  // --set wins
    EXPECT_NE(js.find("\"point_cloud_range\": [0, -12.8, -3, 25.6, 12.8, 1]"), std::string::npos) << js;

    std::ofstream(tmp_ + "/bad_target.yaml") << "SHIFT_COOR: [0.0, 0.0, 1.6]\nFOV_FILTR: True\n";
    const CmdResult b = test("tcfg_bad", " --target-cfg " + tmp_ + "/bad_target.yaml");
    EXPECT_EQ(b.code, 2) << b.out;
    EXPECT_NE(b.out.find("bad_target.yaml:2"), std::string::npos) << b.out;
    EXPECT_NE(b.out.find("FOV_FILTR"), std::string::npos) << b.out;
    // the shipped target files load
    for (const char* t : {"kitti_from_waymo", "nuscenes_from_waymo", "sim_kitti_like_from_waymo_like",
                          "sim_nuscenes_like_from_waymo_like"}) {
        const CmdResult s = test(std::string("ship_") + t, std::string(" --no-eval --target-cfg ") + LSF_SOURCE_DIR +
                                                               "/data/cfgs/dataset_targets/" + t + ".yaml");
        EXPECT_EQ(s.code, 0) << t << s.out;
    }
}

// The label or result lines of a file whose LiDAR-frame centre lies inside the tiny config's range
// in x and y ([0, 25.6) x [-12.8, 12.8)), DontCare kept; counts the lines dropped.
std::string lines_in_range(const std::string& path, const lsf::Calib& calib, int* dropped) {
    std::istringstream in(lsf::read_file_text(path));
    std::string line, kept;
    while (std::getline(in, line)) {
        std::istringstream f(line);
        std::string type;
        double v[14] = {};
        f >> type;
        for (double& x : v) f >> x;  // truncated .. ry; location x y z = fields 11..13
        const lsf::Vec3 c = lsf::rect_to_lidar({v[10], v[11], v[12]}, calib);
        const bool inside = c[0] >= 0 && c[0] < 25.6 && c[1] >= -12.8 && c[1] < 12.8;
        if (type == "DontCare" || inside)
            kept += line + "\n";
        else
            ++*dropped;
    }
    return kept;
}

TEST_F(CrossDomainCli, EvalInRangeEqualsTheEvaluationOfTheInRangeLines) {
    // A copy of the frames with 20 more cars per label file, 30-48 m ahead (beyond the 25.6 m window).
    // `lsf test` with TEST.EVAL_IN_RANGE reports what `lsf eval` reports on copies of the label and
    // result files holding only the lines inside the model's range; without it the far cars count
    // (missed: the recall, and so the AP, falls).
    const std::string far = tmp_ + "/far";
    fs::copy(data_, far, fs::copy_options::recursive);
    for (const char* id : kIds) {
        const lsf::Calib calib = lsf::read_kitti_calib(far + "/training/calib/" + id + ".txt");
        std::ofstream lab(far + "/training/label_2/" + id + ".txt", std::ios::app);
        for (int k = 0; k < 20; ++k) {
            const lsf::Vec3 c = lsf::lidar_to_rect({30.0 + 6.0 * (k % 4), -10.0 + 5.0 * (k / 4), -1.7}, calib);
            lab << lsf::strprintf("Car 0.00 0 0.00 600.0 170.0 640.0 200.0 1.50 1.60 3.90 %.2f %.2f %.2f 0.00\n",
                                  c[0], c[1], c[2]);
        }
    }
    auto test_far = [&](const std::string& out, const std::string& extra) {
        return run_lsf("test --ckpt " + ckpt_ + " --data " + far + " --split train --out " + tmp_ + "/" + out +
                       " --no-progress --set MODEL.POST_PROCESSING.SCORE_THRESH=0.0"
                       " --set DATA_CONFIG.FOV_POINTS_ONLY=False" + extra);
    };
    const CmdResult r = test_far("inrange", " --set DATA_CONFIG.TEST.EVAL_IN_RANGE=True"),
                    all = test_far("allrange", " --set DATA_CONFIG.TEST.EVAL_IN_RANGE=False");
    ASSERT_EQ(r.code, 0) << r.out;
    ASSERT_EQ(all.code, 0) << all.out;
    const std::string labels = tmp_ + "/inrange_labels", res = tmp_ + "/inrange_results";
    fs::create_directories(labels);
    fs::create_directories(res);
    int labels_dropped = 0, results_dropped = 0;
    for (const char* id : kIds) {
        const lsf::Calib calib = lsf::read_kitti_calib(far + "/training/calib/" + id + ".txt");
        std::ofstream(labels + "/" + id + ".txt")
            << lines_in_range(far + "/training/label_2/" + id + ".txt", calib, &labels_dropped);
        std::ofstream(res + "/" + id + ".txt") << lines_in_range(results("inrange", id), calib, &results_dropped);
    }
    EXPECT_EQ(labels_dropped, 80);  // exactly the added far cars
    const CmdResult ev = run_lsf("eval --labels " + labels + " --results " + res + " --frames " + far +
                                 "/ImageSets/train.txt --classes Car --json " + tmp_ + "/inrange_eval.json");
    ASSERT_EQ(ev.code, 0) << ev.out;
    const std::string js = lsf::read_file_text(tmp_ + "/inrange/eval.json"),
                      ej = lsf::read_file_text(tmp_ + "/inrange_eval.json"),
                      aj = lsf::read_file_text(tmp_ + "/allrange/eval.json");
    // The per-class block (bbox, bev, 3d, aos at every difficulty) and the reported values.
    auto aps = [](const std::string& j) {
        const size_t a = j.find("\"Car\": {"), p = j.find("\"protocol\""), r = j.find("\"reported\"");
        return a == std::string::npos || p == std::string::npos || r == std::string::npos
                   ? std::string("(missing)")
                   : j.substr(a, p - a) + j.substr(r);
    };
    EXPECT_NE(aps(js), "(missing)") << js;
    EXPECT_EQ(aps(ej), aps(js));
    EXPECT_NE(js.find("\"eval_in_range\": true"), std::string::npos) << js;
    EXPECT_NE(aps(aj), aps(js)) << "the far cars, missed, should lower the AP without the range filter";
}
