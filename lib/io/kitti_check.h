// Validation of a KITTI-format dataset root (`lsf check`): every frame of the split has points,
// labels and calib; point files are a whole number of points and finite; label lines have 15
// numeric fields and a known class; point values are within plausible limits (point_limits.h);
// calib matrices are present, finite and invertible; the optional ring
// file matches the point count; labelled boxes with no LiDAR point are warnings.
// Every issue names the file and the line or byte offset.
#pragma once
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "lib/io/point_limits.h"

namespace lsf {

struct CheckIssue {
    bool error = true;     // false = warning
    std::string file;      // path of the offending file
    std::string location;  // "line 3", "byte offset 1024" or "" (whole file)
    std::string message;
    std::string str() const;  // "error: FILE:LOCATION: message"
};

struct KittiCheckOptions {
    std::string split = "";                // ImageSets/<split>.txt; "" = every split file present, else all frames
    std::string subset = "training";       // training/ (labels required) or testing/ (no labels)
    std::string velodyne_dir = "velodyne";
    int num_point_features = 4;
    bool check_box_points = true;          // warn for boxes with no LiDAR point
    PointLimits point_limits;              // values outside are errors (column 3 = intensity)
    std::function<void(int64_t done, int64_t total)> progress;  // optional
};

struct KittiCheckReport {
    std::vector<CheckIssue> issues;
    int64_t frames = 0, points = 0, errors = 0, warnings = 0;
    std::map<std::string, int64_t> objects;  // per class, over all checked label files
    bool ok() const { return errors == 0; }
};

KittiCheckReport check_kitti_dataset(const std::string& root, const KittiCheckOptions& opts = {});

}  // namespace lsf
