// Around the KITTI evaluation: loading a label / result folder pair, the JSON report of
// `lsf eval --json` (AP in percent), and ST3D's Closed Gap of three such reports.
// JSON layout: {"Car": {"bbox": {"easy": .., "moderate": .., "hard": ..}, "bev": {..}, "3d": {..},
//               "aos": {..}, "by_range": {"0-30": {"bbox": ..}, ..}}, ..}  (first overlap set),
// with an EvalProtocol also "protocol": {..} and "reported": {"Car": {"bev": .., "3d": ..}}.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "lib/eval/kitti_eval.h"

namespace lsf::eval {

struct EvalSet {
    std::vector<std::string> frames;                 // "000123"
    std::vector<std::vector<KittiObject>> gt, det;  // per frame, file order
};

// Frames: the ids of frames_file (ImageSets format) or, when empty, every LABEL_DIR/*.txt, sorted.
// A missing result file for a frame is an error naming it; an empty file means no detections.
// Files are read with parse_eval_objects (any object type, as the devkit).
EvalSet load_eval_set(const std::string& label_dir, const std::string& result_dir,
                      const std::string& frames_file);

// Label (15 or 16 fields) or result (16 fields) lines as the devkit reads them: the type may be any
// word (compared case-insensitively later, e.g. "car" or "Bus"), unlike lib/io's strict reader;
// numbers must be finite, a label's occlusion an integer. Errors name `name` and the line.
std::vector<KittiObject> parse_eval_objects(const std::string& text, bool result, const std::string& name);

// class -> metric ("bbox", "bev", "3d", "aos") -> difficulty ("easy", "moderate", "hard") -> AP %.
using ApTable = std::map<std::string, std::map<std::string, std::map<std::string, double>>>;

// APs of the first overlap set (R40 or R11) of every evaluated class; "aos" only when computed,
// "bev" / "3d" only when the devkit evaluates them.
ApTable ap_table(const EvalResult& r, bool r40);

// A bin label "0-30" and its result, for the "by_range" entries.
struct RangeResult {
    std::string label;
    EvalResult result;
};
// ST3D's evaluation of Waymo and nuScenes with the KITTI code (kitti_utils.py
// transform_annotations_to_kitti_format), for 360-degree targets: every object gets the dummy 2-D
// box [0, 0, 50, 50], truncation 0 and occlusion 0, so Easy = Moderate = Hard and every labelled
// object counts; a type equal (case-insensitively) to one of `classes` becomes that class,
// "Vehicle" becomes "Car" (Waymo's name), any other type "Person_sitting" (never counted for Car);
// DontCare lines (no 3-D box) are dropped.
std::vector<KittiObject> to_overall_objects(const std::vector<KittiObject>& objs,
                                            const std::vector<std::string>& classes);

// How an evaluation was made, for the "protocol" and "reported" entries of the JSON report
// (docs/eval.md): eval_mode "kitti" reports the Moderate column, "overall" the one value of the
// dummy-box protocol (printed in the Moderate column; Easy and Hard are equal to it). `settings`
// are extra "protocol" members, each a key and a JSON value written as it is.
struct EvalProtocol {
    std::string eval_mode = "kitti";
    std::vector<std::pair<std::string, std::string>> settings;
};
// The one line per evaluated class that a cross-domain table quotes: BEV and 3-D AP at the reported
// difficulty, e.g. "Car AP_R40@0.70 overall (dummy 2-D boxes; the Moderate column): BEV 43.09 3D 27.61".
std::string reported_summary(const EvalResult& r, bool r40, const std::string& eval_mode);

std::string eval_json(const EvalResult& r, bool r40, const std::vector<RangeResult>& ranges,
                      const EvalProtocol* protocol = nullptr);

// Closed Gap (ST3D): (AP_model - AP_source) / (AP_oracle - AP_source) x 100 for every entry
// present in all three tables; the gap is reported as "n/a" when oracle == source.
std::string closed_gap_report(const ApTable& source, const ApTable& oracle, const ApTable& model);

}  // namespace lsf::eval
