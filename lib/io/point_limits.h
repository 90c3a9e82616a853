// Plausible-value limits for point clouds: a finite but absurd value (one point with intensity
// 1e30, a coordinate of 1e20 m) passes the readers' finiteness check and then poisons training
// (BatchNorm running_var = inf) or prints absurd boxes, so the dataset layer, `lsf check` and
// `lsf detect` compare every point against generous limits and, by policy, reject the cloud, clip
// the values or drop the points. The defaults pass every real format: KITTI reflectance [0, 1],
// nuScenes 0..255, raw Waymo intensity (up to ~1.4e5 observed), 16-bit sensors; sensors reach 300 m.
#pragma once
#include <cstdint>
#include <string>

#include "lib/io/point_cloud.h"

namespace lsf {

struct PointLimits {
    double max_abs_xyz = 1000.0;       // metres: |x|, |y|, |z| <= max_abs_xyz
    double intensity_min = 0.0;        // intensity_min <= intensity <= intensity_max
    double intensity_max = 1e6;
    int intensity_column = 3;          // column checked against the intensity range; -1 = none
};

// What a loader does with a cloud holding values outside the limits.
enum class OutOfLimits {
    Error,  // throw lsf::Error naming the file, the first bad point and the count
    Clip,   // clamp the bad values into the limits (a warning, once per file)
    Drop,   // remove the bad points (and their rings; a warning, once per file)
};
OutOfLimits out_of_limits_from_name(const std::string& name);  // "error", "clip", "drop"
const char* out_of_limits_name(OutOfLimits p);

// Throws when the limits are unusable (non-finite, max_abs_xyz <= 0, empty intensity range).
void validate_point_limits(const PointLimits& lim, const std::string& where);

struct LimitViolations {
    int64_t points = 0;        // points with at least one value outside (NaN counts as outside)
    int64_t first_point = -1;  // index of the first such point in the cloud
    int first_column = -1;     // its first bad column (0..2 = x y z, else the intensity column)
    double first_value = 0;
    bool any() const { return points > 0; }
    // "point 17: intensity (column 3) 1e+30 outside the plausible range [0, 1e+06] (2 points in all)"
    std::string str(const PointLimits& lim) const;
};

LimitViolations find_out_of_limits(const PointCloud& pc, const PointLimits& lim);

// Applies the policy to pc (name = the file, used in messages) and returns what was found.
// Error: throws "NAME: ... outside the plausible range ...". Clip / Drop: modifies pc and prints
// one warning per name and process (warn_once).
LimitViolations enforce_point_limits(PointCloud& pc, const PointLimits& lim, OutOfLimits policy,
                                     const std::string& name);

// Prints "warning: MSG" to stderr the first time `key` is seen in this process (thread-safe);
// returns whether it printed.
bool warn_once(const std::string& key, const std::string& msg);

}  // namespace lsf
