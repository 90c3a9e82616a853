// Reading the AP of one class out of an `lsf test` eval.json (docs/eval.md), tolerant of the layout:
// the class object may sit at the top or under a wrapper ("classes", "R40", ...), metrics may be
// spelled "bev" / "AP_BEV" / "bev_r40" and "3d" / "AP_3D", difficulties "easy" / "moderate" / "hard" /
// "overall" (a bare number under a metric is the overall value). Entries marked R11 are skipped. A
// top-level "reported" object ({"Car": {"bev": .., "3d": ..}}: the value the evaluation protocol
// quotes) is read as difficulty "reported".
// The JSON is read with yaml-cpp (JSON is YAML's flow style), so no second parser is needed.
#pragma once
#include <map>
#include <string>

namespace lsf::exp {

// metric ("bev", "3d") -> difficulty ("easy", "moderate", "hard", "overall") -> AP in percent.
struct ApValues {
    std::map<std::string, std::map<std::string, double>> ap;
    // The report has no entry for the class: the model made no detection of it, so the devkit did not
    // evaluate it; every AP reads as 0.
    bool not_evaluated = false;
    // The value a table reports: `difficulty` when present; "overall" and "reported" fall back to
    // "moderate" (on
    // data with dummy 2-D boxes, the Waymo / nuScenes protocol, all difficulties are equal). Throws
    // naming `source` when neither is there.
    double get(const std::string& metric, const std::string& difficulty, const std::string& source) const;
};

// `name` is used in errors (the file). Throws when the text is not a JSON object, or when the class
// entry holds no BEV or 3D AP.
ApValues parse_eval_json(const std::string& text, const std::string& cls, const std::string& name);
ApValues read_eval_json(const std::string& path, const std::string& cls);

}  // namespace lsf::exp
