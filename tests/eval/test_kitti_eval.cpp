// Tests of lib/eval/kitti_eval.h on hand-computed cases: every number below is worked out in the
// comment next to it from the devkit rules (the ten devkit conventions of docs/eval.md),
// not from this implementation. Also edge cases (empty frames, no detections, yaw near +-pi,
// IoU exactly at the threshold, duplicates, absent classes) and thread-count independence.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <random>

#include "lib/core/check.h"
#include "lib/eval/kitti_eval.h"

using namespace lsf;
using namespace lsf::eval;

namespace {
const double kPi = 3.14159265358979323846;

// Object number k of a frame: 2-D box 60 px high at x = 100k, 3-D car at x = 5k, z = 20.
KittiObject object(const std::string& type, int k, double score = 0, double alpha = 0) {
    KittiObject o;
    o.type = type;
    o.bbox = {100.0 * k, 100, 100.0 * k + 60, 160};
    o.box = {1.5, 1.6, 3.9, 5.0 * k, 1.6, 20, 0.1};
    o.alpha = alpha;
    o.score = score;
    o.has_score = true;
    return o;
}

EvalResult run(const std::vector<std::vector<KittiObject>>& gt,
               const std::vector<std::vector<KittiObject>>& det,
               std::vector<std::string> classes = {"Car"}) {
    EvalOptions opt;
    opt.classes = classes;
    return evaluate_kitti(gt, det, opt);
}

// AP of the first class, first overlap set.
double ap(const EvalResult& r, Metric m, int diff, bool r40 = true, int set = 0) {
    const Curve& c = r.classes[0].precision[set][m][diff];
    return r40 ? ap_r40(c) : ap_r11(c);
}
}  // namespace

TEST(KittiEval, PerfectDetectorScoresNMinusOneOver40) {
    for (int n : {1, 2, 5, 17, 40}) {
        std::vector<KittiObject> g, d;
        for (int k = 0; k < n; ++k) {
            g.push_back(object("Car", k));
            d.push_back(object("Car", k, 1.0 - 0.01 * k));
        }
        const EvalResult r = run({g}, {d});
        for (int m = 0; m < 3; ++m)
            for (int diff = 0; diff < 3; ++diff) {
                EXPECT_NEAR(ap(r, Metric(m), diff), 100.0 * (n - 1) / 40, 1e-9) << n;
                // R11 counts entries 0, 4, ..., < n: floor((n - 1) / 4) + 1 of 11.
                EXPECT_NEAR(ap(r, Metric(m), diff, false), 100.0 * ((n - 1) / 4 + 1) / 11, 1e-9);
            }
    }
    // With > 40 boxes the 41 thresholds all have precision 1.
    std::vector<KittiObject> g, d;
    for (int k = 0; k < 100; ++k) {
        g.push_back(object("Car", k));
        d.push_back(object("Car", k, 0.5 + 0.001 * k));
    }
    const EvalResult r = run({g}, {d});
    EXPECT_NEAR(ap(r, k3d, 1), 100.0, 1e-9);
    EXPECT_NEAR(ap(r, kBbox, 2, false), 100.0, 1e-9);
}

TEST(KittiEval, ThresholdsOnePer40thOfRecall) {
    // 80 GT, all TP. Score i is kept unless (i+2)/80 - r* < r* - (i+1)/80: i = 0 (r* = 0), i = 1
    // (r* = 1/40: 3/80 - 1/40 = 1/80 >= 0), i = 2 is skipped (4/80 - 2/40 = 0 < 1/80), then every
    // odd i: 0, 1, 3, 5, ..., 79 = 41 thresholds.
    std::vector<double> s;
    for (int i = 0; i < 80; ++i) s.push_back(1.0 - i / 100.0);
    const auto t = kitti_thresholds(s, 80);
    ASSERT_EQ(t.size(), 41u);
    EXPECT_DOUBLE_EQ(t[0], 1.0);
    EXPECT_DOUBLE_EQ(t[1], 1.0 - 1 / 100.0);
    EXPECT_DOUBLE_EQ(t[2], 1.0 - 3 / 100.0);
    EXPECT_DOUBLE_EQ(t[40], 1.0 - 79 / 100.0);
    EXPECT_TRUE(kitti_thresholds({}, 10).empty());
}

TEST(KittiEval, PrecisionCurveAndAos) {
    // 3 GT; detections TP 0.9, FP 0.8, TP 0.7, FP 0.6, TP 0.5. Thresholds [0.9, 0.7, 0.5],
    // precision [1, 2/3, 3/5]: R40 = (2/3 + 3/5) / 40 * 100 = 3.1667, R11 = 100 / 11.
    // AOS: TP alphas off by 0, pi, pi/2 -> similarity 1, 0, 0.5; [1/1, 1/3, 1.5/5] -> R40 1.5833.
    std::vector<KittiObject> g = {object("Car", 0), object("Car", 1), object("Car", 2)};
    std::vector<KittiObject> d = {object("Car", 0, 0.9, 0.0), object("Car", 5, 0.8),
                                  object("Car", 1, 0.7, kPi), object("Car", 6, 0.6),
                                  object("Car", 2, 0.5, kPi / 2)};
    const EvalResult r = run({g}, {d});
    ASSERT_TRUE(r.compute_aos);
    for (int m = 0; m < 3; ++m) {
        EXPECT_NEAR(ap(r, Metric(m), 0), (2.0 / 3 + 3.0 / 5) / 40 * 100, 1e-9);
        EXPECT_NEAR(ap(r, Metric(m), 0, false), 100.0 / 11, 1e-9);
    }
    EXPECT_NEAR(ap_r40(r.classes[0].aos[0][1]), (1.0 / 3 + 0.3) / 40 * 100, 1e-9);
    // One detection with alpha = -10 switches AOS off (devkit).
    d[3].alpha = -10;
    EXPECT_FALSE(run({g}, {d}).compute_aos);
}

TEST(KittiEval, OverlapExactlyAtThresholdIsAMiss) {
    // 2 GT (so R40 can be nonzero). GT 0's detection overlaps 7000 / 10000 = 0.7 exactly in 2-D.
    KittiObject g0 = object("Car", 0), g1 = object("Car", 1);
    g0.bbox = {0, 0, 100, 100};
    KittiObject d0 = g0, d1 = g1;
    d0.score = 0.9, d1.score = 0.8;
    d0.bbox = {0, 0, 70, 100};
    // bbox: only d1 is a TP: thresholds [0.8] -> precision[0] = 1/2 -> R40 = 0, R11 = 50/11.
    EvalResult r = run({{g0, g1}}, {{d0, d1}});
    EXPECT_NEAR(ap(r, kBbox, 1, false), 50.0 / 11, 1e-9);
    EXPECT_NEAR(ap(r, k3d, 1), 100.0 / 40, 1e-9);  // the 3-D boxes are perfect: (2-1)/40
    d0.bbox = {0, 0, 70.0001, 100};                 // just above: both TP
    r = run({{g0, g1}}, {{d0, d1}});
    EXPECT_NEAR(ap(r, kBbox, 1), 100.0 / 40, 1e-9);
}

TEST(KittiEval, HeightTruncationOcclusionRules) {
    // GT height exactly 40 px is ignored for Easy (<= 40) and valid for Moderate.
    KittiObject g0 = object("Car", 0), g1 = object("Car", 1), g2 = object("Car", 2);
    g0.bbox[3] = g0.bbox[1] + 40;
    g1.truncated = 0.15;  // exactly the Easy limit: kept (truncation > 0.15 is dropped)
    g2.occluded = 1;      // Easy drops it, Moderate keeps it
    std::vector<KittiObject> d = {g0, g1, g2};
    for (int k = 0; k < 3; ++k) d[k].score = 0.9 - 0.1 * k;
    const EvalResult r = run({{g0, g1, g2}}, {d});
    EXPECT_EQ(r.classes[0].num_valid_gt[0][0], 1);  // Easy: only g1
    EXPECT_EQ(r.classes[0].num_valid_gt[0][1], 3);
    // The detection on the ignored GT is neither TP nor FP: Easy is perfect with n = 1 (R40 0,
    // R11 100/11); Moderate perfect with n = 3: 2/40.
    EXPECT_NEAR(ap(r, kBbox, 0, false), 100.0 / 11, 1e-9);
    EXPECT_NEAR(ap(r, kBbox, 1), 5.0, 1e-9);
}

TEST(KittiEval, DetectionHeightIsTruncatedToInt) {
    // Detection of height 39.9 -> 39 < 40: ignored in Easy, so it cannot be a TP or FP there.
    // Two GT of height 60; detections for both, one of height 39.9 (2-D box IoU still > 0.7?
    // no: 39.9/60 = 0.665), so give both GT a 3-D-perfect detection and look at 3-D Easy.
    KittiObject g0 = object("Car", 0), g1 = object("Car", 1);
    KittiObject d0 = g0, d1 = g1;
    d0.score = 0.9;
    d1.score = 0.8;
    d1.bbox[3] = d1.bbox[1] + 39.9;
    EvalResult r = run({{g0, g1}}, {{d0, d1}});
    // Easy 3-D: d1 ignored absorbs g1; TP scores [0.9], n = 2 -> precision [1] -> R11 100/11, R40 0.
    EXPECT_NEAR(ap(r, k3d, 0, false), 100.0 / 11, 1e-9);
    EXPECT_NEAR(ap(r, k3d, 0), 0.0, 1e-9);
    EXPECT_NEAR(ap(r, k3d, 1), 2.5, 1e-9);  // Moderate (25 px): both TP -> 1/40
    d1.bbox[3] = d1.bbox[1] + 40.5;          // int(40.5) = 40, not < 40: valid
    r = run({{g0, g1}}, {{d0, d1}});
    EXPECT_NEAR(ap(r, k3d, 0), 2.5, 1e-9);
}

TEST(KittiEval, SmallDetectionOfAnyClassAbsorbsGroundTruth) {
    // Car GT 0, 1, 2. A: Car on 0 (0.9). B: a 20-px Pedestrian exactly on GT 1 (0.5), ignored for
    // every difficulty. C: Car on 1 (0.3). D: Car on 2 (0.2). Threshold pass: GT 1 takes B (highest
    // score) -> TP scores [0.9, 0.2], thresholds [0.9, 0.2]; precision pass at 0.2: GT 1 prefers the
    // valid C -> TP 3, FP 0 -> precision [1, 1] -> R40 = 1/40 = 2.5 (it would be 5.0 if B counted
    // as nothing).
    std::vector<KittiObject> g = {object("Car", 0), object("Car", 1), object("Car", 2)};
    KittiObject b = object("Pedestrian", 1, 0.5);
    b.bbox[3] = b.bbox[1] + 20;
    std::vector<KittiObject> d = {object("Car", 0, 0.9), b, object("Car", 1, 0.3), object("Car", 2, 0.2)};
    const EvalResult r = run({g}, {d});
    EXPECT_NEAR(ap(r, k3d, 1), 2.5, 1e-9);
    d.erase(d.begin() + 1);
    EXPECT_NEAR(ap(run({g}, {d}), k3d, 1), 5.0, 1e-9);
}

TEST(KittiEval, NeighbourClassesAndTrucks) {
    // GT: Car 0, Car 1, Van 2, Truck 3. Car detections on all four (0.9, 0.8, 0.7, 0.6).
    // Van: ignored GT, its detection is neither TP nor FP. Truck: -1, its detection is an FP.
    // Thresholds [0.9, 0.8]; at 0.8: TP 2 FP 0 -> precision [1, 1]: R40 = 2.5. The truck FP
    // (score 0.6) is below every threshold, so add a Truck detection above: score 0.85 ->
    // precision at 0.8 = 2/3 -> R40 = (2/3)/40*100.
    std::vector<KittiObject> g = {object("Car", 0), object("Car", 1), object("Van", 2), object("Truck", 3)};
    std::vector<KittiObject> d = {object("Car", 0, 0.9), object("Car", 1, 0.8), object("Car", 2, 0.7),
                                  object("Car", 3, 0.85)};
    const EvalResult r = run({g}, {d});
    for (int m = 0; m < 3; ++m) EXPECT_NEAR(ap(r, Metric(m), 1), (2.0 / 3) / 40 * 100, 1e-9);
    d[3].score = 0.6;
    EXPECT_NEAR(ap(run({g}, {d}), k3d, 1), 2.5, 1e-9);
    d[2].score = 0.95;  // a Van hit scored above everything is still not an FP
    EXPECT_NEAR(ap(run({g}, {d}), k3d, 1), 2.5, 1e-9);
}

TEST(KittiEval, DontCareOnlyInBboxMetric) {
    // GT Car 0, Car 1, DontCare over object slot 5's 2-D box. Detections: Car 0 (0.9), a Car in the
    // DontCare area (0.8), Car 1 (0.7). Thresholds [0.9, 0.7]. bbox: the 0.8 detection is absorbed
    // -> precision [1, 1] -> R40 2.5. bev / 3d: it is an FP -> [1, 2/3] -> R40 1.6667.
    KittiObject dc = object("DontCare", 5);
    dc.box = {-1, -1, -1, -1000, -1000, -1000, -10};
    std::vector<KittiObject> g = {object("Car", 0), dc, object("Car", 1)};
    std::vector<KittiObject> d = {object("Car", 0, 0.9), object("Car", 5, 0.8), object("Car", 1, 0.7)};
    const EvalResult r = run({g}, {d});
    EXPECT_NEAR(ap(r, kBbox, 1), 2.5, 1e-9);
    EXPECT_NEAR(ap(r, kBev, 1), (2.0 / 3) / 40 * 100, 1e-9);
    EXPECT_NEAR(ap(r, k3d, 1), (2.0 / 3) / 40 * 100, 1e-9);
    // Absorption needs intersection / detection area > 0.7 (strict): a detection half inside is an FP.
    d[1].bbox[0] -= 30;
    d[1].bbox[2] -= 30;
    EXPECT_NEAR(ap(run({g}, {d}), kBbox, 1), (2.0 / 3) / 40 * 100, 1e-9);
}

TEST(KittiEval, DuplicatesNegativeScoresYawWrap) {
    // Duplicates: each GT detected twice; scores 0.9 / 0.85 (dup) and 0.8 / 0.75 (dup).
    // Thresholds [0.9, 0.8]; at 0.8 TP 2 FP 1 -> [1, 2/3].
    std::vector<KittiObject> g = {object("Car", 0), object("Car", 1)};
    std::vector<KittiObject> d = {object("Car", 0, 0.9), object("Car", 0, 0.85), object("Car", 1, 0.8),
                                  object("Car", 1, 0.75)};
    EXPECT_NEAR(ap(run({g}, {d}), k3d, 1), (2.0 / 3) / 40 * 100, 1e-9);
    // Negative scores are ordinary scores.
    for (auto& x : d) x.score -= 2;
    EXPECT_NEAR(ap(run({g}, {d}), k3d, 1), (2.0 / 3) / 40 * 100, 1e-9);
    // Yaw near +-pi: GT at pi - 0.001, detection at -pi + 0.001 is the same box.
    g[0].box.ry = kPi - 0.001;
    g[1].box.ry = -kPi + 0.0005;
    g[0].alpha = kPi - 0.001;
    std::vector<KittiObject> e = {object("Car", 0, 0.9, -kPi + 0.001), object("Car", 1, 0.8)};
    e[0].box.ry = -kPi + 0.001;
    e[1].box.ry = kPi - 0.0005;
    const EvalResult r = run({g}, {e});
    EXPECT_NEAR(ap(r, k3d, 1), 2.5, 1e-9);
    EXPECT_NEAR(ap(r, kBev, 1), 2.5, 1e-9);
    EXPECT_NEAR(ap_r40(r.classes[0].aos[0][1]), 2.5, 1e-4);  // cos(2pi - 0.002) ~ 1
}

TEST(KittiEval, EmptyFramesAbsentClassesAndNoDetections) {
    // Frames without GT and frames without detections; Cyclist detections but no Cyclist GT.
    std::vector<std::vector<KittiObject>> g = {
        {}, {object("Car", 0), object("Car", 1)}, {}, {object("Car", 2)}};
    std::vector<std::vector<KittiObject>> d = {
        {object("Cyclist", 3, 0.4)}, {object("Car", 0, 0.9), object("Car", 1, 0.8)}, {}, {}};
    const EvalResult r = run(g, d, {"Car", "Pedestrian", "Cyclist"});
    ASSERT_EQ(r.classes.size(), 3u);
    EXPECT_TRUE(r.classes[0].evaluated);
    // Car: 3 valid GT, TP 0.9, 0.8 -> thresholds [0.9, 0.8] -> precision [1, 1] -> 1/40.
    EXPECT_NEAR(ap(r, k3d, 1), 2.5, 1e-9);
    EXPECT_FALSE(r.classes[1].evaluated);  // no Pedestrian detection: not evaluated (devkit)
    EXPECT_TRUE(r.classes[2].evaluated);   // Cyclist: no GT -> AP 0
    EXPECT_EQ(ap_r40(r.classes[2].precision[0][k3d][1]), 0.0);
    EXPECT_EQ(ap_r11(r.classes[2].precision[0][kBbox][0]), 0.0);
    const std::string table = format_openpcdet_table(r);
    EXPECT_EQ(table.find("Pedestrian"), std::string::npos);
    // No detections at all.
    const EvalResult none = run(g, {{}, {}, {}, {}});
    EXPECT_FALSE(none.classes[0].evaluated);
    EXPECT_EQ(format_openpcdet_table(none), "");
    EXPECT_THROW(run(g, d, {"Bus"}), lsf::Error);
    EXPECT_THROW(run(g, {{}}, {"Car"}), lsf::Error);
}

TEST(KittiEval, TableFormat) {
    // Perfect with n = 2: precision [1, 1]: R11 = entry 0 only = 100/11, R40 = 1/40.
    std::vector<KittiObject> g = {object("Car", 0), object("Car", 1)};
    std::vector<KittiObject> d = {object("Car", 0, 0.9), object("Car", 1, 0.8)};
    const std::string t = format_openpcdet_table(run({g}, {d}));
    const std::string expect =
        "Car AP@0.70, 0.70, 0.70:\n"
        "bbox AP:9.0909, 9.0909, 9.0909\n"
        "bev  AP:9.0909, 9.0909, 9.0909\n"
        "3d   AP:9.0909, 9.0909, 9.0909\n"
        "aos  AP:9.09, 9.09, 9.09\n"
        "Car AP_R40@0.70, 0.70, 0.70:\n"
        "bbox AP:2.5000, 2.5000, 2.5000\n"
        "bev  AP:2.5000, 2.5000, 2.5000\n"
        "3d   AP:2.5000, 2.5000, 2.5000\n"
        "aos  AP:2.50, 2.50, 2.50\n"
        "Car AP@0.70, 0.50, 0.50:\n";
    EXPECT_EQ(t.substr(0, expect.size()), expect);
}

TEST(KittiEval, DistanceBins) {
    // Car 0 at z = 20 (distance ~20 m), Car 1 moved to z = 40. Bin [0, 30): Car 1 is ignored, its
    // detection too; Car 0 alone -> n = 1 -> R11 100/11.
    std::vector<KittiObject> g = {object("Car", 0), object("Car", 1)};
    g[1].box.z = 40;
    std::vector<KittiObject> d = {object("Car", 0, 0.9), object("Car", 1, 0.8)};
    d[1].box.z = 40;
    EvalOptions opt;
    opt.classes = {"Car"};
    opt.range_min = 0;
    opt.range_max = 30;
    EvalResult r = evaluate_kitti({g}, {d}, opt);
    EXPECT_EQ(r.classes[0].num_valid_gt[0][1], 1);
    EXPECT_NEAR(ap(r, k3d, 1, false), 100.0 / 11, 1e-9);
    opt.range_min = 30;
    opt.range_max = 50;
    r = evaluate_kitti({g}, {d}, opt);
    EXPECT_EQ(r.classes[0].num_valid_gt[0][1], 1);
    EXPECT_NEAR(ap(r, k3d, 1, false), 100.0 / 11, 1e-9);
}

TEST(KittiEval, ThreadCountIndependent) {
    std::mt19937 rng(17);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<std::vector<KittiObject>> g(200), d(200);
    for (int f = 0; f < 200; ++f)
        for (int k = 0; k < 8; ++k) {
            KittiObject o = object(u(rng) < 0.8 ? "Car" : "Pedestrian", k);
            o.occluded = int(u(rng) * 3);
            o.truncated = u(rng) * 0.6;
            g[f].push_back(o);
            if (u(rng) < 0.8) {
                KittiObject e = o;
                e.box.x += 0.3 * (u(rng) - 0.5);
                e.box.z += 0.5 * (u(rng) - 0.5);
                e.box.ry += 0.2 * (u(rng) - 0.5);
                e.bbox[0] += 5 * (u(rng) - 0.5);
                e.score = u(rng);
                e.alpha = u(rng);
                d[f].push_back(e);
            }
        }
    omp_set_num_threads(1);
    const EvalResult a = run(g, d, {"Car", "Pedestrian"});
    omp_set_num_threads(2);
    const EvalResult b = run(g, d, {"Car", "Pedestrian"});
    EXPECT_EQ(format_openpcdet_table(a), format_openpcdet_table(b));
    for (size_t c = 0; c < 2; ++c) {
        EXPECT_EQ(a.classes[c].precision, b.classes[c].precision);
        EXPECT_EQ(a.classes[c].aos, b.classes[c].aos);
    }
    EXPECT_GT(ap(a, k3d, 1), 20.0);
}
