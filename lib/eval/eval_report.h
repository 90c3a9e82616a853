// Around the KITTI evaluation: loading a label / result folder pair, the JSON report of
// `lsf eval --json` (AP in percent), and ST3D's Closed Gap of three such reports.
// JSON layout: {"Car": {"bbox": {"easy": .., "moderate": .., "hard": ..}, "bev": {..}, "3d": {..},
//               "aos": {..}, "by_range": {"0-30": {"bbox": ..}, ..}}, ..}  (first overlap set).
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
std::string eval_json(const EvalResult& r, bool r40, const std::vector<RangeResult>& ranges);

// Closed Gap (ST3D): (AP_model - AP_source) / (AP_oracle - AP_source) x 100 for every entry
// present in all three tables; the gap is reported as "n/a" when oracle == source.
std::string closed_gap_report(const ApTable& source, const ApTable& oracle, const ApTable& model);

}  // namespace lsf::eval
