// Tests of ST3D's 360-degree evaluation with the KITTI code (eval::to_overall_objects, the
// "overall" EVAL_MODE of lsf test / lsf eval, docs/eval.md): on constructed labels and results the
// overall AP equals the value computed by hand below, Easy = Moderate = Hard, and it differs from
// the KITTI-mode value the same files give; the JSON report's "protocol" and "reported" entries.
#include <gtest/gtest.h>

#include "lib/eval/eval_report.h"

using namespace lsf;
using namespace lsf::eval;

namespace {

// Camera-frame labels (h w l x y z ry). A: an easy car (2-D box 100 px high); B: a car 20 px high
// (below every KITTI minimum height); C: a car with occlusion 2 (Hard only); D: a Van; a DontCare.
const char* kLabels =
    "Car 0.00 0 0 100 150 200 250 1.5 1.6 3.9 0 1.7 10 0\n"
    "Car 0.00 0 0 300 150 350 170 1.5 1.6 3.9 5 1.7 20 0\n"
    "Car 0.00 2 0 500 150 600 250 1.5 1.6 3.9 -5 1.7 15 0\n"
    "Van 0.00 0 0 700 150 800 250 2.0 1.8 4.5 -5 1.7 30 0\n"
    "DontCare -1 -1 -10 0 0 50 50 -1 -1 -1 -1000 -1000 -1000 -10\n";
// Detections: exactly on A (0.9), on B (0.8, its 2-D box also 20 px high), a Car on the Van (0.85).
const char* kResults =
    "Car -1 -1 0 100 150 200 250 1.5 1.6 3.9 0 1.7 10 0 0.9\n"
    "Car -1 -1 0 300 150 350 170 1.5 1.6 3.9 5 1.7 20 0 0.8\n"
    "Car -1 -1 0 700 150 800 250 2.0 1.8 4.5 -5 1.7 30 0 0.85\n";

EvalResult run(bool overall) {
    std::vector<KittiObject> gt = parse_eval_objects(kLabels, false, "labels"),
                             det = parse_eval_objects(kResults, true, "results");
    const std::vector<std::string> classes = {"Car"};
    if (overall) {
        gt = to_overall_objects(gt, classes);
        det = to_overall_objects(det, classes);
    }
    EvalOptions o;
    o.classes = classes;
    return evaluate_kitti({gt}, {det}, o);
}

}  // namespace

TEST(OverallMode, ConversionSetsDummyBoxesAndMapsNames) {
    std::vector<KittiObject> in = parse_eval_objects(kLabels, false, "labels");
    in[0].type = "car";
    KittiObject v = in[3];
    v.type = "Vehicle";
    in.push_back(v);
    const std::vector<KittiObject> out = to_overall_objects(in, {"Car", "Pedestrian"});
    ASSERT_EQ(out.size(), 5u);  // DontCare dropped
    const std::vector<std::string> names = {"Car", "Car", "Car", "Person_sitting", "Car"};
    for (size_t i = 0; i < out.size(); ++i) {
        EXPECT_EQ(out[i].type, names[i]) << i;
        EXPECT_EQ(out[i].bbox, (std::array<double, 4>{0, 0, 50, 50}));
        EXPECT_EQ(out[i].truncated, 0.0);
        EXPECT_EQ(out[i].occluded, 0);
        EXPECT_EQ(out[i].box.z, in[i < 4 ? i : i + 1].box.z);  // the 3-D box is untouched
    }
}

TEST(OverallMode, HandComputedApAndOneValueInEveryColumn) {
    // Overall: 3 valid cars (A, B, C; the Van becomes Person_sitting, never counted for Car).
    // Threshold pass: TP scores 0.9 (A), 0.8 (B); N_gt = 3 keeps both as thresholds (the first with
    // r = 2/3 against r* = 0, the second as the last). Precision at 0.9: 1 TP, 0 FP -> 1; at 0.8:
    // A, B TP and the Car on the Van (0.85) an FP -> 2/3. R40 = (1/40) x 2/3 x 100 = 1.6667
    // (entry 1 only); R11 = (1/11) x 1 x 100 = 9.0909 (entry 0 only).
    const EvalResult o = run(true);
    ASSERT_EQ(o.classes.size(), 1u);
    const ClassResult& c = o.classes[0];
    ASSERT_TRUE(c.eval_3d);
    for (int m : {kBev, k3d})
        for (int d = 0; d < 3; ++d) {
            EXPECT_NEAR(ap_r40(c.precision[0][m][d]), 100.0 / 40 * 2 / 3, 1e-9) << m << " " << d;
            EXPECT_NEAR(ap_r11(c.precision[0][m][d]), 100.0 / 11, 1e-9) << m << " " << d;
            EXPECT_EQ(c.num_valid_gt[m][d], 3);
        }
    // KITTI mode on the same files: Moderate has one valid car (A; B too low, C too occluded, the
    // Van ignored, the 20-px detection ignored): one threshold, R40 = 0, and Hard adds C (still 0).
    const EvalResult k = run(false);
    EXPECT_EQ(k.classes[0].num_valid_gt[k3d][1], 1);
    EXPECT_EQ(ap_r40(k.classes[0].precision[0][k3d][1]), 0.0);
    EXPECT_NEAR(ap_r11(k.classes[0].precision[0][k3d][1]), 100.0 / 11, 1e-9);

    // The report: "reported" = the Moderate column; the protocol names the mode.
    EvalProtocol p;
    p.eval_mode = "overall";
    p.settings = {{"shift_coor", "[0, 0, 1.8]"}};
    const std::string js = eval_json(o, true, {}, &p);
    EXPECT_NE(js.find("\"reported\": {\"Car\": {\"bev\": 1.6667, \"3d\": 1.6667}}"), std::string::npos) << js;
    EXPECT_NE(js.find("\"eval_mode\": \"overall\""), std::string::npos) << js;
    EXPECT_NE(js.find("\"reported_difficulty\": \"moderate\""), std::string::npos) << js;
    EXPECT_NE(js.find("\"shift_coor\": [0, 0, 1.8]"), std::string::npos) << js;
    EXPECT_NE(js.find("\"3d\": {\"easy\": 1.6667, \"moderate\": 1.6667, \"hard\": 1.6667}"), std::string::npos) << js;
    EXPECT_EQ(eval_json(o, true, {}).find("protocol"), std::string::npos);  // lsf eval's old layout without one
    const std::string line = reported_summary(o, true, "overall");
    EXPECT_NE(line.find("Car AP_R40@0.70 overall"), std::string::npos) << line;
    EXPECT_NE(line.find("BEV 1.67 3D 1.67"), std::string::npos) << line;
    EXPECT_NE(reported_summary(k, true, "kitti").find("Car AP_R40@0.70 moderate: BEV 0.00 3D 0.00"), std::string::npos);
}
