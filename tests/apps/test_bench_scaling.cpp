// The scaling helpers of the benchmarks (apps/bench/scaling.h): the log-log power-law fit recovers
// the exponent of exact synthetic data, median and range, the sweep plan; and the JSON schema of a
// tiny `lsf bench sparse --sweep` and `lsf bench detector --sweep --threads-scaling` run, of
// `lsf bench detector --vs-cfg` (two detectors interleaved) and of `lsf bench point`.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "apps/bench/scaling.h"
#include "tests/cli_util.h"

namespace {

using lsf::bench::fit_power_law;
using lsf::bench::spread_of;

TEST(BenchScaling, PowerFitRecoversExponent) {
    for (double b : {0.5, 1.0, 1.25, 2.0}) {
        std::vector<double> x, y;
        for (double v : {5e3, 1.2e4, 3e4, 7.5e4, 1.5e5}) x.push_back(v), y.push_back(3e-6 * std::pow(v, b));
        const auto f = fit_power_law(x, y);
        ASSERT_TRUE(f.ok);
        EXPECT_NEAR(f.b, b, 1e-9);
        EXPECT_NEAR(f.a / 3e-6, 1.0, 1e-7);
        EXPECT_NEAR(f.r2, 1.0, 1e-9);
        EXPECT_EQ(f.n, 5);
    }
    // An affine cost (constant + linear) fits b < 1; noise lowers r2.
    std::vector<double> x = {1e4, 1e5}, y = {0.1 + 1e-6 * 1e4, 0.1 + 1e-6 * 1e5};
    EXPECT_LT(fit_power_law(x, y).b, 0.9);
    EXPECT_LT(fit_power_law({1, 2, 3, 4}, {1, 4, 2, 8}).r2, 0.9);
    // Too few usable points, non-positive values skipped.
    EXPECT_FALSE(fit_power_law({1e4}, {1.0}).ok);
    EXPECT_FALSE(fit_power_law({1e4, 1e4}, {1.0, 2.0}).ok);
    const auto g = fit_power_law({0, 10, 100}, {5, 10, 100});
    EXPECT_TRUE(g.ok);
    EXPECT_EQ(g.n, 2);
    EXPECT_NEAR(g.b, 1.0, 1e-12);
}

TEST(BenchScaling, SpreadIsMedianAndRange) {
    auto s = spread_of({5, 1, 3, 2, 4});
    EXPECT_EQ(s.median, 3);
    EXPECT_EQ(s.min, 1);
    EXPECT_EQ(s.max, 5);
    EXPECT_EQ(s.n, 5);
    EXPECT_EQ(spread_of({4, 1, 2, 3}).median, 3);  // upper median, as median_of
    EXPECT_EQ(spread_of({}).n, 0);
}

TEST(BenchScaling, SweepPlanAndCloud) {
    const auto all = lsf::bench::sweep_targets(0);
    ASSERT_GE(all.size(), 5u);
    EXPECT_EQ(all.front(), 5e3);
    EXPECT_EQ(all.back(), 1.5e5);
    EXPECT_EQ(lsf::bench::sweep_targets(2).size(), 2u);
    auto st = lsf::bench::sweep_step(5e3, 2e4);
    EXPECT_EQ(st.merged, 1);
    EXPECT_DOUBLE_EQ(st.keep, 0.25);
    st = lsf::bench::sweep_step(1.5e5, 6e4);
    EXPECT_EQ(st.merged, 3);
    EXPECT_DOUBLE_EQ(st.keep, 1.5e5 / 1.8e5);
    std::vector<float> pts;
    for (int i = 0; i < 1000; ++i) pts.insert(pts.end(), {float(i), 1.f, 0.5f, 0.2f});
    EXPECT_EQ(lsf::bench::sweep_cloud(pts, 3, 1.0).size(), 3 * pts.size());
    const auto half = lsf::bench::sweep_cloud(pts, 1, 0.5);
    EXPECT_GT(half.size(), pts.size() / 4);
    EXPECT_LT(half.size(), 3 * pts.size() / 4);
    EXPECT_EQ(half, lsf::bench::sweep_cloud(pts, 1, 0.5));  // seeded
}

std::string slurp(const std::string& path) {
    std::ifstream f(path);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

// Every object of the JSON array `key`: its text.
std::vector<std::string> array_items(const std::string& json, const std::string& key) {
    std::vector<std::string> out;
    const size_t at = json.find("\"" + key + "\":");
    if (at == std::string::npos) return out;
    const size_t end = json.find(']', at);
    for (size_t p = json.find('{', at); p < end; p = json.find('{', p + 1)) out.push_back(json.substr(p, json.find('}', p) - p + 1));
    return out;
}

double field(const std::string& obj, const std::string& k) {
    std::smatch m;
    const std::regex re("\"" + k + "\": *([-0-9.eE+]+)");
    return std::regex_search(obj, m, re) ? std::stod(m[1]) : NAN;
}

void check_points(const std::vector<std::string>& items) {
    for (const std::string& it : items) {
        for (const char* k : {"voxels", "median_ms", "min_ms", "max_ms", "pct_fma_peak", "floor_ratio"})
            EXPECT_TRUE(std::isfinite(field(it, k))) << k << " in " << it;
        EXPECT_GT(field(it, "voxels"), 0);
        EXPECT_LE(field(it, "min_ms"), field(it, "median_ms"));
        EXPECT_LE(field(it, "median_ms"), field(it, "max_ms"));
        // Positive only: the FMA peak is measured in the same run, and on a loaded machine it comes
        // out low (ratios of 0.99 and 0.44 were seen beside training runs), so a bound near 1 would
        // test the machine's load; the benchmark reports the ratio.
        EXPECT_GT(field(it, "floor_ratio"), 0.0) << it;
    }
}

TEST(BenchScaling, SparseSweepJson) {
    const std::string json = "/tmp/lsf_test_sweep_" + std::to_string(getpid()) + ".json";
    const auto r = lsf::test::run_lsf("bench sparse --sweep --quick --sweep-points 2 --sweep-profiles 1 --reps 1 "
                                      "--threads 1 --json " + json);
    ASSERT_EQ(r.code, 0) << r.out;
    const std::string j = slurp(json);
    std::filesystem::remove(json);
    const auto items = array_items(j, "sweep");
    ASSERT_GE(items.size(), 2u) << j;  // 2 points per source, 1 profile (+ the real scan when present)
    EXPECT_EQ(items.size() % 2, 0u);
    EXPECT_LT(field(items[0], "voxels"), 8000);  // the first target is 5 k voxels (thinned frame)
    check_points(items);
    EXPECT_TRUE(std::isfinite(field(j, "sweep_exponent_b"))) << j;
    EXPECT_NE(j.find("\"sweep_source/0\""), std::string::npos);
    EXPECT_NE(r.out.find("fit time = a * voxels^b"), std::string::npos) << r.out;
}

TEST(BenchScaling, DetectorSweepAndThreadsJson) {
    const std::string json = "/tmp/lsf_test_dsweep_" + std::to_string(getpid()) + ".json";
    const auto r = lsf::test::run_lsf("bench detector --cfg " + std::string(LSF_SOURCE_DIR) +
                                      "/data/cfgs/sim/second_iou_tiny.yaml --sweep --threads-scaling --sweep-points 2"
                                      " --sweep-profiles 1 --reps 1 --threads 2 --json " + json);
    ASSERT_EQ(r.code, 0) << r.out;
    const std::string j = slurp(json);
    std::filesystem::remove(json);
    const auto items = array_items(j, "detector_sweep");
    ASSERT_GE(items.size(), 2u) << j;
    check_points(items);
    for (const char* k : {"detector_sweep_exponent_b", "scaling_forward_speedup_median", "scaling_train_speedup_median",
                          "scaling_forward_efficiency", "dense_ceiling_ms"})
        EXPECT_TRUE(std::isfinite(field(j, k))) << k << " in " << j;
    EXPECT_GT(field(j, "scaling_forward_speedup_median"), 0);
}

// --vs-cfg: PV-RCNN (the overfit config) against the tiny SECOND-IoU, interleaved: a finite ratio
// with its range, both sides' stage totals, and PV-RCNN's FPS share (512 keypoints) for side A only.
TEST(BenchScaling, DetectorVsCfgJson) {
    const std::string json = "/tmp/lsf_test_vs_" + std::to_string(getpid()) + ".json";
    const std::string cfgs = std::string(LSF_SOURCE_DIR) + "/data/cfgs/sim/";
    const auto r = lsf::test::run_lsf("bench detector --cfg " + cfgs + "pv_rcnn_overfit.yaml --vs-cfg " + cfgs +
                                      "second_iou_tiny.yaml --reps 2 --threads 2 --json " + json);
    ASSERT_EQ(r.code, 0) << r.out;
    const std::string j = slurp(json);
    std::filesystem::remove(json);
    const double med = field(j, "forward_a_over_b_median");
    EXPECT_GT(med, 0) << j;
    EXPECT_LE(field(j, "forward_a_over_b_min"), med);
    EXPECT_GE(field(j, "forward_a_over_b_max"), med);
    EXPECT_GT(field(j, "A_forward_median_ms/total"), field(j, "A_forward_median_ms/pfe"));
    EXPECT_GT(field(j, "B_forward_median_ms/roi_head"), 0);
    EXPECT_EQ(field(j, "A_fps_keypoints"), 512);
    const double share = field(j, "A_fps_share_median");
    EXPECT_GT(share, 0);
    EXPECT_LT(share, 1);
    EXPECT_EQ(j.find("B_fps_share_median"), std::string::npos);  // SECOND-IoU samples no keypoints
    EXPECT_NE(j.find("load_average_start"), std::string::npos);
    EXPECT_NE(r.out.find("forward A / B per repetition"), std::string::npos) << r.out;
    const auto bad = lsf::test::run_lsf("bench detector --cfg " + cfgs + "second_iou_tiny.yaml --vs-cfg " + cfgs +
                                        "second_iou_tiny.yaml --lsf");
    EXPECT_EQ(bad.code, 2) << bad.out;
    EXPECT_NE(bad.out.find("--vs-cfg runs alone"), std::string::npos) << bad.out;
}

// `lsf bench point --json`: the waymo-like stress frame has >= 150,000 points and 4096 keypoints.
TEST(BenchScaling, PointBenchStressFrameJson) {
    const std::string kitti = std::string(LSF_REAL_DATA_DIR) + "/kitti_openpcdet_pr653/training/velodyne/000000.bin";
    if (!std::filesystem::exists(kitti)) GTEST_SKIP() << "real data not found at " << kitti;
    const std::string json = "/tmp/lsf_test_point_" + std::to_string(getpid()) + ".json";
    const auto r = lsf::test::run_lsf("bench point --repeats 1 --threads 2 --kitti " + kitti + " --json " + json);
    ASSERT_EQ(r.code, 0) << r.out;
    const std::string j = slurp(json);
    std::filesystem::remove(json);
    EXPECT_GE(field(j, "waymo_like_150k/points"), 150000) << j;
    EXPECT_EQ(field(j, "waymo_like_150k/keypoints"), 4096);
    EXPECT_EQ(field(j, "kitti_range/keypoints"), 2048);
    for (const char* k : {"waymo_like_150k/fps_median_ms", "kitti_range/fps_median_ms", "kitti_whole/fps_median_ms"}) {
        EXPECT_GT(field(j, k), 0) << k;
        EXPECT_TRUE(std::isfinite(field(j, k))) << k;
    }
}

}  // namespace
