// End-to-end tests of `lsf train`, `lsf test` and `lsf detect` (apps/cmd_{train,test,detect}.cpp,
// apps/trainer.*), run through the built binary (LSF_BIN) on simulated frames written by
// `lsf simulate`: the overfit check (4 dense frames of data/sim_profiles/overfit-dense.yaml,
// data/cfgs/sim/second_iou_overfit.yaml, Car 3D AP_R40 moderate >= 90 by the built-in KITTI
// evaluation, `lsf detect` agreeing with `lsf test` line for line, `lsf detect --precision bf16`
// agreeing with f32 within the bf16 tolerance), the bf16 error path without the CPU feature
// (LSF_FORCE_NO_BF16=1), and on 4 small kitti-like
// frames with data/cfgs/sim/second_iou_tiny.yaml: exact resumption (2 epochs straight == 1 +
// resume 1, checkpoints byte for byte), the NaN/Inf stop keeping the last good checkpoint, and
// valid result files on a real KITTI frame; the PV-RCNN overfit check (data/cfgs/sim/pv_rcnn_overfit.yaml
// on the same 4 dense frames, 3D AP_R40 moderate >= 90).
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "lib/core/cpu_features.h"
#include "lib/io/io_util.h"
#include "tests/cli_util.h"

namespace fs = std::filesystem;

namespace {

using lsf::read_file_text;
using lsf::test::CmdResult;
using lsf::test::kNoAug;
using lsf::test::kTinyCfg;
using lsf::test::run_lsf;


// The overfit check: a dense-traffic profile (2.5 m mount, 16-20 cars within 36 m) whose 4 frames
// of seed 45 hold 50 KITTI-moderate cars, and a config sized to it (80 epochs at LR 0.01).
const std::string kDenseProfile = std::string(LSF_SOURCE_DIR) + "/data/sim_profiles/overfit-dense.yaml";
const std::string kOverfitCfg = std::string(LSF_SOURCE_DIR) + "/data/cfgs/sim/second_iou_overfit.yaml";

class TrainCli : public ::testing::Test {
protected:
    static std::string tmp_, data_;
    static void SetUpTestSuite() {
        // A fixed-length name, so the runs' inputs do not vary with the PID's digits (a dependence of
        // the numerics on the path length was suspected once and did not reproduce: docs/determinism.md).
        char name[40];
        std::snprintf(name, sizeof name, "lsf_test_train_%010d", int(getpid()));
        tmp_ = (fs::temp_directory_path() / name).string();
        fs::create_directories(tmp_);
        data_ = tmp_ + "/sim";
        const CmdResult r = lsf::test::simulate_profile(tmp_, lsf::test::kSmallNoisyProfile, 4, 0);
        ASSERT_EQ(r.code, 0) << r.out;
    }
    static void TearDownTestSuite() { fs::remove_all(tmp_); }
    static std::string train_args(const std::string& run) {
        return lsf::test::tiny_train_args(data_, tmp_ + "/" + run);
    }
};
std::string TrainCli::tmp_, TrainCli::data_;

// metrics.csv: the column `name` of every row.
std::vector<double> csv_column(const std::string& path, const std::string& name) {
    std::ifstream f(path);
    std::string line, cell;
    std::getline(f, line);
    std::stringstream hs(line);
    int col = -1, k = 0;
    while (std::getline(hs, cell, ',')) {
        if (cell == name) col = k;
        ++k;
    }
    std::vector<double> v;
    if (col < 0) return v;
    while (std::getline(f, line)) {
        std::stringstream ls(line);
        for (int i = 0; std::getline(ls, cell, ','); ++i)
            if (i == col) v.push_back(std::stod(cell));
    }
    return v;
}

// "Car AP_R40@0.70, 0.70, 0.70:" block, the "3d   AP:e, m, h" line -> moderate.
double car_3d_r40_moderate(const std::string& table) {
    const size_t blk = table.find("Car AP_R40@0.70, 0.70, 0.70:");
    if (blk == std::string::npos) return -1;
    const size_t l = table.find("3d   AP:", blk);
    if (l == std::string::npos) return -1;
    double e, m, h;
    if (std::sscanf(table.c_str() + l, "3d   AP:%lf, %lf, %lf", &e, &m, &h) != 3) return -1;
    return m;
}

std::string frame_id(int i) {
    char id[16];
    std::snprintf(id, sizeof id, "%06d", i);
    return id;
}

// Moderate Car ground truth of frames 0..n-1 as lib/eval/kitti_eval.cpp counts it (clean_frame):
// 2-D box height > 25 px, occlusion <= 1, truncation <= 0.3.
int moderate_cars(const std::string& label_dir, int n) {
    int g = 0;
    for (int i = 0; i < n; ++i) {
        std::ifstream in(label_dir + "/" + frame_id(i) + ".txt");
        std::string type;
        double trunc, alpha, x0, y0, x1, y1;
        int occ;
        std::string line;
        while (std::getline(in, line)) {
            std::stringstream ss(line);
            if (!(ss >> type >> trunc >> occ >> alpha >> x0 >> y0 >> x1 >> y1)) continue;
            g += type == "Car" && occ <= 1 && trunc <= 0.3 && y1 - y0 > 25.0;
        }
    }
    return g;
}

// The ground truth of frames 0..n-1 submitted as ranked detections, through `lsf eval`. The devkit's
// AP_R40 samples at most one threshold per true positive (getThresholds), so with G < 41 moderate
// cars even perfect detections score (G - 1) / 40 (37.5 on 16); with G >= 41 they score 100.
double oracle_ap(const std::string& data, int n, const std::string& dir) {
    fs::create_directories(dir);
    int k = 0;
    for (int i = 0; i < n; ++i) {
        std::ifstream in(data + "/training/label_2/" + frame_id(i) + ".txt");
        std::ofstream out(dir + "/" + frame_id(i) + ".txt");
        std::string line;
        char score[32];
        while (std::getline(in, line)) std::snprintf(score, sizeof score, " %.4f", 0.99 - 0.001 * ++k), out << line << score << "\n";
    }
    const CmdResult r = run_lsf("eval --labels " + data + "/training/label_2 --results " + dir);
    return r.code == 0 ? car_3d_r40_moderate(r.out) : -1;
}

// Mean of the first and of the last k values.
std::pair<double, double> head_tail_mean(const std::vector<double>& v, size_t k) {
    double first = 0, last = 0;
    for (size_t i = 0; i < k; ++i) first += v[i] / double(k), last += v[v.size() - 1 - i] / double(k);
    return {first, last};
}

// The detections `lsf detect` prints: class x y z l w h heading score per line.
struct PrintedBox {
    double v[8];
};
std::vector<PrintedBox> printed_boxes(const std::string& out) {
    std::vector<PrintedBox> b;
    std::stringstream ss(out);
    std::string line;
    while (std::getline(ss, line)) {
        PrintedBox p;
        char cls[32];
        if (std::sscanf(line.c_str(), "%31s %lf %lf %lf %lf %lf %lf %lf %lf", cls, &p.v[0], &p.v[1], &p.v[2], &p.v[3],
                        &p.v[4], &p.v[5], &p.v[6], &p.v[7]) == 9 && std::string(cls) == "Car")
            b.push_back(p);
    }
    return b;
}

// The bf16 end-to-end tolerance (docs/performance.md): every f32 detection scoring >= 0.3 has a
// bf16 detection within 0.2 m (centre), 0.1 m (each size), 0.05 rad (heading) and 0.02 (score), the
// median centre difference is <= 1 cm, and the two lists hold as many detections scoring >= 0.3
// (+-1 for a score at the cut). The loose per-box bounds allow NMS to keep the other one of two
// overlapping candidates of near-equal score (seen: 11.5 cm apart, scores 0.0075 apart); the
// median holds the rest to bf16 rounding (measured: a few mm).
void expect_bf16_matches_f32(const std::vector<PrintedBox>& f32, const std::vector<PrintedBox>& bf16) {
    double worst[4] = {0, 0, 0, 0};  // centre, size, heading, score
    std::vector<double> centre;
    int strong32 = 0, strong16 = 0;
    for (const PrintedBox& b : bf16) strong16 += b.v[7] >= 0.3;
    for (const PrintedBox& a : f32) {
        if (a.v[7] < 0.3) continue;
        ++strong32;
        const PrintedBox* best = nullptr;
        double dc = 1e9;
        for (const PrintedBox& b : bf16) {
            const double d = std::hypot(a.v[0] - b.v[0], a.v[1] - b.v[1], a.v[2] - b.v[2]);
            if (d < dc) dc = d, best = &b;
        }
        ASSERT_NE(best, nullptr) << "no bf16 detection at all";
        double ds = 0;
        for (int k = 3; k < 6; ++k) ds = std::max(ds, std::abs(a.v[k] - best->v[k]));
        const double dh = std::abs(std::remainder(a.v[6] - best->v[6], 2 * M_PI));
        const double d[4] = {dc, ds, dh, std::abs(a.v[7] - best->v[7])};
        for (int k = 0; k < 4; ++k) worst[k] = std::max(worst[k], d[k]);
        centre.push_back(dc);
    }
    ASSERT_FALSE(centre.empty());
    std::sort(centre.begin(), centre.end());
    const double median = centre[centre.size() / 2];
    std::printf("bf16 vs f32 detect: %d / %d detections >= 0.3; centre median %.4f m, worst centre %.4f m, size "
                "%.4f m, heading %.4f rad, score %.4f\n", strong32, strong16, median, worst[0], worst[1], worst[2],
                worst[3]);
    EXPECT_GT(strong32, 8);
    EXPECT_LE(std::abs(strong32 - strong16), 1);
    EXPECT_LE(median, 0.01);
    EXPECT_LE(worst[0], 0.2);
    EXPECT_LE(worst[1], 0.1);
    EXPECT_LE(worst[2], 0.05);
    EXPECT_LE(worst[3], 0.02);
}

TEST_F(TrainCli, OverfitsFourFramesAndDetectAgreesWithTest) {
    const std::string dense = tmp_ + "/dense", run = tmp_ + "/overfit";
    const CmdResult si = run_lsf("simulate --profile " + kDenseProfile + " --frames 4 --val-frames 0 --seed 45 --out " + dense);
    ASSERT_EQ(si.code, 0) << si.out;
    // The premise: enough moderate cars for AP_R40 to reach 100 (50 measured on these frames).
    const int g = moderate_cars(dense + "/training/label_2", 4);
    ASSERT_GE(g, 41) << "moderate Car ground truth on the 4 frames";

    const CmdResult tr = run_lsf("train --cfg " + kOverfitCfg + " --data " + dense + " --out " + run + kNoAug +
                                 " --no-progress");
    ASSERT_EQ(tr.code, 0) << tr.out;
    const std::vector<double> loss = csv_column(run + "/metrics.csv", "loss"),
                              rpn = csv_column(run + "/metrics.csv", "rpn_loss");
    ASSERT_EQ(loss.size(), 320u);  // the config's 80 epochs x 4 frames at batch 1
    ASSERT_EQ(rpn.size(), 320u);
    const auto [first, last] = head_tail_mean(loss, 8);
    const auto [rpn_first, rpn_last] = head_tail_mean(rpn, 8);
    // Measured: loss 2.37 -> 0.25 (the IoU head's cross-entropy against soft targets has a floor),
    // anchor-head loss 1.64 -> 0.0009.
    EXPECT_LT(last, first / 5) << "loss " << first << " -> " << last;
    EXPECT_LT(rpn_last, rpn_first / 100) << "rpn loss " << rpn_first << " -> " << rpn_last;
    ASSERT_TRUE(fs::exists(run + "/ckpt/checkpoint_epoch_80.lsf"));
    EXPECT_FALSE(fs::exists(run + "/ckpt/checkpoint_epoch_75.lsf"));  // keeps the newest 5
    EXPECT_TRUE(fs::exists(run + "/ckpt/checkpoint_epoch_76.lsf"));
    EXPECT_TRUE(fs::exists(run + "/train.log"));

    const CmdResult te = run_lsf("test --ckpt " + run + "/ckpt/checkpoint_epoch_80.lsf --data " + dense +
                                 " --split train --out " + tmp_ + "/test --render 1");
    ASSERT_EQ(te.code, 0) << te.out;
    const double ap = car_3d_r40_moderate(te.out), oracle = oracle_ap(dense, 4, tmp_ + "/oracle");
    std::printf("overfit on 4 dense frames (%d moderate cars): loss %.3f -> %.3f, rpn loss %.4f -> %.4f, "
                "Car 3D AP_R40 moderate %.2f (ranked ground truth %.2f)\n",
                g, first, last, rpn_first, rpn_last, ap, oracle);
    EXPECT_NEAR(oracle, 100.0, 1e-3);  // G >= 41: the metric can reach 100
    EXPECT_GE(ap, 90.0) << te.out;     // the overfit target (measured 100.00; 97.2-100 over seeds)
    EXPECT_TRUE(fs::exists(tmp_ + "/test/bev/000000.png"));
    for (int i = 0; i < 4; ++i) EXPECT_TRUE(fs::exists(tmp_ + "/test/final_result/data/" + frame_id(i) + ".txt"));

    // detect on frame 000001 (config from the checkpoint) == test's result file for that frame.
    const std::string f = dense + "/training";
    const CmdResult de = run_lsf("detect --ckpt " + run + "/ckpt/checkpoint_epoch_80.lsf --points " + f +
                                 "/velodyne/000001.bin --calib " + f + "/calib/000001.txt --image-size 1242,375"
                                 " --out " + tmp_ + "/det1.txt --render " + tmp_ + "/det1.png");
    ASSERT_EQ(de.code, 0) << de.out;
    const std::string det1 = read_file_text(tmp_ + "/det1.txt");
    EXPECT_GT(std::count(det1.begin(), det1.end(), '\n'), 8);  // frame 1 holds 15 moderate cars
    EXPECT_EQ(det1, read_file_text(tmp_ + "/test/final_result/data/000001.txt"));
    EXPECT_TRUE(fs::exists(tmp_ + "/det1.png"));

    // --precision int8: `lsf test` calibrates itself on the split (here all 4 frames, --calib-frames 4)
    // and says so; the overfit model keeps its AP within 1.5 points of f32's; `lsf detect
    // --precision int8` calibrated on --calib-data finds as many cars as f32 within 2.
    if (lsf::cpu_has_avx512_vnni()) {
        const std::string test8 = "test --ckpt " + run + "/ckpt/checkpoint_epoch_80.lsf --data " + dense +
                                  " --split train --precision int8 --no-progress";
        const CmdResult t8 = run_lsf(test8 + " --out " + tmp_ + "/test_int8 --calib-frames 4 --save-calib " + tmp_ +
                                     "/int8.calib");
        ASSERT_EQ(t8.code, 0) << t8.out;
        EXPECT_NE(t8.out.find("int8 calibration: 4 frames (split 'train'"), std::string::npos) << t8.out;
        // The saved calibration, read back, gives the same results to the byte; a broken one is refused
        // naming the file and line.
        const CmdResult r8 = run_lsf(test8 + " --out " + tmp_ + "/test_int8_file --calib-file " + tmp_ + "/int8.calib");
        ASSERT_EQ(r8.code, 0) << r8.out;
        EXPECT_NE(r8.out.find("int8 calibration: read from"), std::string::npos) << r8.out;
        EXPECT_EQ(read_file_text(tmp_ + "/test_int8/result.txt"), read_file_text(tmp_ + "/test_int8_file/result.txt"));
        for (int i = 0; i < 4; ++i)
            EXPECT_EQ(read_file_text(tmp_ + "/test_int8/final_result/data/" + frame_id(i) + ".txt"),
                      read_file_text(tmp_ + "/test_int8_file/final_result/data/" + frame_id(i) + ".txt"));
        std::string calib = read_file_text(tmp_ + "/int8.calib");
        lsf::write_file_atomic(tmp_ + "/bad.calib", calib.substr(0, calib.find("act_max")) + "act_max 1 x\n");
        const CmdResult b8 = run_lsf(test8 + " --out " + tmp_ + "/test_int8_bad --calib-file " + tmp_ + "/bad.calib");
        EXPECT_EQ(b8.code, 2) << b8.out;
        EXPECT_NE(b8.out.find("bad.calib:4: 'x' is not a number"), std::string::npos) << b8.out;
        lsf::write_file_atomic(tmp_ + "/short.calib", calib.substr(0, calib.find("act_max")) + "act_max 1 2\n");
        const CmdResult s8 = run_lsf(test8 + " --out " + tmp_ + "/test_int8_short --calib-file " + tmp_ + "/short.calib");
        EXPECT_EQ(s8.code, 2) << s8.out;
        EXPECT_NE(s8.out.find("short.calib: int8 calibration: 2 ranges"), std::string::npos) << s8.out;
        const double ap8 = car_3d_r40_moderate(t8.out);
        std::printf("overfit model, Car 3D AP_R40 moderate: f32 %.2f, int8 %.2f\n", ap, ap8);
        EXPECT_GE(ap8, ap - 1.5) << t8.out;
        const std::string det = "detect --ckpt " + run + "/ckpt/checkpoint_epoch_80.lsf --points " + f +
                                "/velodyne/000001.bin --calib " + f + "/calib/000001.txt";
        const CmdResult e32 = run_lsf(det), e8 = run_lsf(det + " --precision int8 --calib-data " + dense +
                                                         " --calib-split train");
        ASSERT_EQ(e8.code, 0) << e8.out;
        EXPECT_NE(e8.out.find("int8 calibration: 4 frames"), std::string::npos) << e8.out;
        const long n32 = long(printed_boxes(e32.out).size()), n8 = long(printed_boxes(e8.out).size());
        EXPECT_GT(n8, 8);
        EXPECT_LE(std::labs(n8 - n32), 2) << e8.out;
    }

    // The same frame with --precision bf16 (BEV backbone and dense head in bf16) against f32.
    const std::string detect = "detect --ckpt " + run + "/ckpt/checkpoint_epoch_80.lsf --points " + f +
                               "/velodyne/000001.bin --calib " + f + "/calib/000001.txt";
    const CmdResult d32 = run_lsf(detect + " --precision f32"), d16 = run_lsf(detect + " --precision bf16");
    ASSERT_EQ(d32.code, 0) << d32.out;
    if (!lsf::cpu_has_avx512_bf16()) {
        EXPECT_EQ(d16.code, 2) << d16.out;
        GTEST_SKIP() << "no AVX512_BF16 on this CPU: the bf16 comparison did not run";
    }
    ASSERT_EQ(d16.code, 0) << d16.out;
    expect_bf16_matches_f32(printed_boxes(d32.out), printed_boxes(d16.out));
}

// The PV-RCNN overfit check: data/cfgs/sim/pv_rcnn_overfit.yaml (sim/pv_rcnn.yaml shrunk to the tiny
// trunk, 512 keypoints) on the same 4 dense frames, 80 epochs at batch 1: every loss term falls and
// Car 3D AP_R40 moderate reaches >= 90 (measured 99.85 in 34 s of training on the 2-core machine).
TEST_F(TrainCli, PvRcnnOverfitsFourFrames) {
    const std::string dense = tmp_ + "/dense_pv", run = tmp_ + "/overfit_pv";
    const CmdResult si = run_lsf("simulate --profile " + kDenseProfile + " --frames 4 --val-frames 0 --seed 45 --out " + dense);
    ASSERT_EQ(si.code, 0) << si.out;
    const CmdResult tr = run_lsf("train --cfg " + std::string(LSF_SOURCE_DIR) + "/data/cfgs/sim/pv_rcnn_overfit.yaml"
                                 " --data " + dense + " --out " + run + " --no-progress");
    ASSERT_EQ(tr.code, 0) << tr.out;
    const std::string m = run + "/metrics.csv";
    const std::vector<double> loss = csv_column(m, "loss"), rpn = csv_column(m, "rpn_loss"),
                              point = csv_column(m, "point_loss_cls"), rcnn = csv_column(m, "rcnn_loss");
    ASSERT_EQ(loss.size(), 320u);  // 80 epochs x 4 frames at batch 1
    ASSERT_EQ(point.size(), 320u);
    ASSERT_EQ(rcnn.size(), 320u);
    const auto [first, last] = head_tail_mean(loss, 8);
    const auto [rpn_first, rpn_last] = head_tail_mean(rpn, 8);
    const auto [pt_first, pt_last] = head_tail_mean(point, 8);
    const auto [rc_first, rc_last] = head_tail_mean(rcnn, 8);
    // Measured: loss 3.2 -> 0.26 (the RCNN cls BCE against IoU-based soft targets has a floor),
    // anchor-head loss 1.9 -> 0.0009, point head 0.23 -> 0.0006, RCNN 1.1 -> 0.27.
    EXPECT_LT(last, first / 5) << "loss " << first << " -> " << last;
    EXPECT_LT(rpn_last, rpn_first / 100) << "rpn loss " << rpn_first << " -> " << rpn_last;
    EXPECT_LT(pt_last, pt_first / 10) << "point loss " << pt_first << " -> " << pt_last;
    EXPECT_LT(rc_last, rc_first / 2) << "rcnn loss " << rc_first << " -> " << rc_last;
    const CmdResult te = run_lsf("test --ckpt " + run + "/ckpt/checkpoint_epoch_80.lsf --data " + dense +
                                 " --split train --out " + tmp_ + "/test_pv");
    ASSERT_EQ(te.code, 0) << te.out;
    const double ap = car_3d_r40_moderate(te.out);
    std::printf("PV-RCNN overfit on 4 dense frames: loss %.3f -> %.3f, rpn %.4f -> %.4f, point %.4f -> %.4f, "
                "rcnn %.3f -> %.3f, Car 3D AP_R40 moderate %.2f\n", first, last, rpn_first, rpn_last, pt_first,
                pt_last, rc_first, rc_last, ap);
    EXPECT_GE(ap, 90.0) << te.out;  // the overfit target (measured 99.85)
}

// --precision bf16 without the CPU feature (forced off): exit 2 and a message naming it, before any
// input is read; an unknown precision is an error too.
TEST(PrecisionCli, Bf16WithoutTheCpuFeatureExits2) {
    setenv("LSF_FORCE_NO_BF16", "1", 1);
    const CmdResult d = run_lsf("detect --ckpt /nonexistent.lsf --points /nonexistent.bin --precision bf16");
    const CmdResult t = run_lsf("test --ckpt /nonexistent.lsf --data /nonexistent --precision bf16");
    const CmdResult b = run_lsf("bench detector --cfg " + kTinyCfg + " --precision bf16 --reps 1 --no-torch");
    unsetenv("LSF_FORCE_NO_BF16");
    for (const CmdResult* r : {&d, &t, &b}) {
        EXPECT_EQ(r->code, 2) << r->out;
        EXPECT_NE(r->out.find("AVX512_BF16"), std::string::npos) << r->out;
        EXPECT_EQ(r->out.find("nonexistent"), std::string::npos) << "the CPU is checked first: " << r->out;
    }
    const CmdResult u = run_lsf("detect --ckpt /nonexistent.lsf --points /nonexistent.bin --precision fp16");
    EXPECT_EQ(u.code, 2) << u.out;
    EXPECT_NE(u.out.find("unknown precision 'fp16'"), std::string::npos) << u.out;
}

// --precision int8 without AVX512_VNNI (forced off): exit 2 naming the feature, before any input is read.
TEST(PrecisionCli, Int8WithoutTheCpuFeatureExits2) {
    setenv("LSF_FORCE_NO_VNNI", "1", 1);
    const CmdResult d = run_lsf("detect --ckpt /nonexistent.lsf --points /nonexistent.bin --precision int8");
    const CmdResult t = run_lsf("test --ckpt /nonexistent.lsf --data /nonexistent --precision int8");
    const CmdResult b = run_lsf("bench detector --cfg " + kTinyCfg + " --precision int8 --reps 1 --no-torch");
    unsetenv("LSF_FORCE_NO_VNNI");
    for (const CmdResult* r : {&d, &t, &b}) {
        EXPECT_EQ(r->code, 2) << r->out;
        EXPECT_NE(r->out.find("AVX512_VNNI"), std::string::npos) << r->out;
        EXPECT_EQ(r->out.find("nonexistent"), std::string::npos) << "the CPU is checked first: " << r->out;
    }
}

TEST_F(TrainCli, ResumeIsExact) {
    ASSERT_EQ(run_lsf(train_args("straight") + " --epochs 2").code, 0);
    const CmdResult a = run_lsf(train_args("resumed") + " --epochs 2 --max-iters 4");  // stops after epoch 1
    ASSERT_EQ(a.code, 0) << a.out;
    ASSERT_TRUE(fs::exists(tmp_ + "/resumed/ckpt/checkpoint_epoch_1.lsf"));
    ASSERT_FALSE(fs::exists(tmp_ + "/resumed/ckpt/checkpoint_epoch_2.lsf"));
    const CmdResult b = run_lsf(train_args("resumed") + " --epochs 2 --resume");
    ASSERT_EQ(b.code, 0) << b.out;
    const std::string s = read_file_text(tmp_ + "/straight/ckpt/checkpoint_epoch_2.lsf");
    ASSERT_GT(s.size(), 1000u);
    // Weights, optimizer moments, schedule step, RNG streams, epoch and config: every byte.
    EXPECT_TRUE(s == read_file_text(tmp_ + "/resumed/ckpt/checkpoint_epoch_2.lsf"));
    EXPECT_EQ(csv_column(tmp_ + "/straight/metrics.csv", "loss"), csv_column(tmp_ + "/resumed/metrics.csv", "loss"));
    // Resuming a finished run trains nothing and says so (the checkpoint stays as it was).
    const CmdResult c = run_lsf(train_args("resumed") + " --epochs 2 --resume");
    ASSERT_EQ(c.code, 0) << c.out;
    EXPECT_NE(c.out.find("nothing to train"), std::string::npos) << c.out;
    EXPECT_NE(c.out.find("--epochs N > 2"), std::string::npos) << c.out;
    EXPECT_TRUE(s == read_file_text(tmp_ + "/resumed/ckpt/checkpoint_epoch_2.lsf"));
}

TEST_F(TrainCli, NanLossStopsAndKeepsLastGoodCheckpoint) {
    ASSERT_EQ(run_lsf(train_args("nan") + " --epochs 3 --max-iters 4").code, 0);
    const std::string good = tmp_ + "/nan/ckpt/checkpoint_epoch_1.lsf", bytes = read_file_text(good);
    // An absurd learning rate makes the weights overflow within the next epoch.
    const CmdResult r = run_lsf(train_args("nan") + " --epochs 3 --resume --set OPTIMIZATION.LR=1e38");
    EXPECT_EQ(r.code, 3) << r.out;
    EXPECT_NE(r.out.find("training stopped: the loss is"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("checkpoint_epoch_1.lsf"), std::string::npos) << r.out;
    EXPECT_EQ(read_file_text(good), bytes);
    EXPECT_FALSE(fs::exists(tmp_ + "/nan/ckpt/checkpoint_epoch_3.lsf"));
}

TEST(DetectCli, RealKittiFrameWritesValidResultFile) {
    const std::string real = std::string(LSF_REAL_DATA_DIR) + "/kitti_openpcdet_pr653/training";
    if (!fs::exists(real + "/velodyne/000000.bin")) GTEST_SKIP() << "real data not found at " << real;
    // A checkpoint of the tiny config after 3 steps on one simulated frame, with score threshold 0
    // so that boxes come out: the file format and the camera-frame conversion are under test here,
    // not the accuracy of a simulation-trained model on a real frame.
    const std::string tmp = (fs::temp_directory_path() / ("lsf_test_detect_" + std::to_string(getpid()))).string();
    fs::create_directories(tmp);
    std::ofstream(tmp + "/profile.yaml") << lsf::test::kSmallNoisyProfile;
    ASSERT_EQ(run_lsf("simulate --profile " + tmp + "/profile.yaml --frames 1 --seed 3 --out " + tmp + "/sim").code, 0);
    const CmdResult tr = run_lsf("train --cfg " + kTinyCfg + " --data " + tmp + "/sim --out " + tmp + "/run --epochs 3 "
                                 "--no-progress --set MODEL.POST_PROCESSING.SCORE_THRESH=0.0");
    ASSERT_EQ(tr.code, 0) << tr.out;
    const CmdResult de = run_lsf("detect --ckpt " + tmp + "/run/ckpt/checkpoint_epoch_3.lsf --points " + real +
                                 "/velodyne/000000.bin --format kitti --calib " + real + "/calib/000000.txt --out " +
                                 tmp + "/r.txt --render " + tmp + "/r.png");
    ASSERT_EQ(de.code, 0) << de.out;
    std::ifstream f(tmp + "/r.txt");
    std::string line;
    int lines = 0;
    while (std::getline(f, line)) {
        std::stringstream ss(line);
        std::string type, tok;
        ss >> type;
        EXPECT_EQ(type, "Car");
        int fields = 1;
        while (ss >> tok) {
            EXPECT_TRUE(std::isfinite(std::stod(tok))) << line;
            ++fields;
        }
        EXPECT_EQ(fields, 16) << line;
        ++lines;
    }
    EXPECT_GT(lines, 0);  // score threshold 0: the post-processing keeps the NMS survivors
    EXPECT_NE(de.out.find("detections"), std::string::npos);
    EXPECT_GT(fs::file_size(tmp + "/r.png"), 100u);
    fs::remove_all(tmp);
}

}  // namespace
