// The official KITTI object evaluation (devkit cpp/evaluate_object.cpp, 2017 3-D/BEV version, and
// OpenPCDet kitti_object_eval_python/eval.py): bbox / bev / 3d precision at 41 score thresholds,
// AOS, AP_R11 and AP_R40 for Easy / Moderate / Hard, both OpenPCDet overlap sets.
// Rules and the devkit conventions it reproduces: docs/eval.md.
// Input: per frame, the label-file objects and the result-file detections in file order.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "lib/io/kitti_label.h"

namespace lsf::eval {

enum Metric { kBbox = 0, kBev = 1, k3d = 2 };
constexpr int kNumSamplePts = 41;
using Curve = std::array<double, kNumSamplePts>;  // precision (or AOS) per kept threshold, 0-padded

struct EvalOptions {
    std::vector<std::string> classes = {"Car", "Pedestrian", "Cyclist"};
    // Distance bin [range_min, range_max) in metres, hypot(x, z) of the camera-frame location;
    // disabled when range_max <= 0. Outside the bin, ground truth of the class is ignored (neither
    // TP nor FN) and detections of the class are ignored detections (may absorb, never FP).
    double range_min = 0, range_max = 0;
};

struct ClassResult {
    std::string name;                            // as in EvalOptions::classes
    std::array<std::array<double, 3>, 2> overlap;  // [set][metric] IoU thresholds
    // The devkit evaluates a metric of a class only when the class has a detection usable for it:
    // bbox (and aos) a 2-D box left >= 0; bev x, z != -1000 and w, l > 0; 3d also y != -1000 and
    // h > 0. evaluated = any of them; the curves are computed whenever evaluated.
    bool evaluated = false, eval_image = false, eval_bev = false, eval_3d = false;
    // [set][metric][difficulty] precision curves and [set][difficulty] AOS curves.
    std::array<std::array<std::array<Curve, 3>, 3>, 2> precision{};
    std::array<std::array<Curve, 3>, 2> aos{};
    std::array<std::array<int, 3>, 3> num_valid_gt{};  // [metric][difficulty] (same for all metrics)
};

struct EvalResult {
    std::vector<ClassResult> classes;
    bool compute_aos = false;  // false when any detection has alpha == -10 (devkit)
    size_t num_frames = 0;
};

// AP from a curve: R40 = mean of entries 1..40, R11 = mean of entries 0, 4, ..., 40; x 100.
double ap_r40(const Curve& c);
double ap_r11(const Curve& c);

// Evaluate. gt[i] and det[i] are frame i's label objects and detections (detections need
// has_score; the score may be negative). Throws lsf::Error for unknown class names.
EvalResult evaluate_kitti(const std::vector<std::vector<KittiObject>>& gt,
                          const std::vector<std::vector<KittiObject>>& det, const EvalOptions& opt);

// OpenPCDet get_official_eval_result's printed table (both overlap sets, R11 then R40 blocks)
// for the evaluated classes.
std::string format_openpcdet_table(const EvalResult& r);

// Overlaps used by the evaluation (camera frame, double precision, devkit formulas):
// 2-D IoU without +1; BEV from (x, z, l, w, ry); 3-D with the box spanning [y - h, y].
double image_box_iou(const std::array<double, 4>& a, const std::array<double, 4>& b);
double camera_bev_iou(const CameraBox& a, const CameraBox& b);
double camera_3d_iou(const CameraBox& a, const CameraBox& b);

// The 41-point thresholds of the devkit's getThresholds (scores of true positives, any order).
std::vector<double> kitti_thresholds(std::vector<double> tp_scores, int num_gt);

}  // namespace lsf::eval
