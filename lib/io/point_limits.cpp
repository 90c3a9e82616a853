// Plausible-value limits of point clouds (see point_limits.h): detection, the error / clip / drop
// policies and the once-per-file warning.
#include "lib/io/point_limits.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <set>

#include "lib/core/check.h"

namespace lsf {

OutOfLimits out_of_limits_from_name(const std::string& name) {
    if (name == "error") return OutOfLimits::Error;
    if (name == "clip") return OutOfLimits::Clip;
    if (name == "drop") return OutOfLimits::Drop;
    LSF_FAIL("unknown out-of-range policy '%s' (error, clip, drop)", name.c_str());
}

const char* out_of_limits_name(OutOfLimits p) {
    switch (p) {
        case OutOfLimits::Error: return "error";
        case OutOfLimits::Clip: return "clip";
        case OutOfLimits::Drop: return "drop";
    }
    return "?";
}

void validate_point_limits(const PointLimits& l, const std::string& where) {
    LSF_CHECK(std::isfinite(l.max_abs_xyz) && l.max_abs_xyz > 0, "%s: the coordinate limit must be a finite "
              "number > 0 (got %g)", where.c_str(), l.max_abs_xyz);
    LSF_CHECK(std::isfinite(l.intensity_min) && std::isfinite(l.intensity_max) && l.intensity_min <= l.intensity_max,
              "%s: the intensity range must be finite with min <= max (got [%g, %g])", where.c_str(), l.intensity_min,
              l.intensity_max);
}

namespace {

// The first column of p outside the limits, or -1. NaN fails every comparison, so it is outside.
int bad_column(const float* p, int dim, const PointLimits& l) {
    for (int c = 0; c < 3; ++c)
        if (!(std::fabs(p[c]) <= l.max_abs_xyz)) return c;
    const int ic = l.intensity_column;
    if (ic >= 0 && ic < dim && !(p[ic] >= l.intensity_min && p[ic] <= l.intensity_max)) return ic;
    return -1;
}

}  // namespace

std::string LimitViolations::str(const PointLimits& l) const {
    if (!any()) return "all points within the plausible range";
    static const char* kAxis[3] = {"x", "y", "z"};
    std::string what = first_column < 3
                           ? strprintf("%s = %g m outside the plausible range [-%g, %g]", kAxis[first_column],
                                       first_value, l.max_abs_xyz, l.max_abs_xyz)
                           : strprintf("intensity (column %d) %g outside the plausible range [%g, %g]", first_column,
                                       first_value, l.intensity_min, l.intensity_max);
    return strprintf("point %lld: %s (%lld point%s in all)", (long long)first_point, what.c_str(), (long long)points,
                     points == 1 ? "" : "s");
}

LimitViolations find_out_of_limits(const PointCloud& pc, const PointLimits& lim) {
    LimitViolations v;
    const int64_t n = pc.size();
    for (int64_t i = 0; i < n; ++i) {
        const int c = bad_column(pc.point(i), pc.dim, lim);
        if (c < 0) continue;
        if (v.points++ == 0) {
            v.first_point = i;
            v.first_column = c;
            v.first_value = pc.point(i)[c];
        }
    }
    return v;
}

LimitViolations enforce_point_limits(PointCloud& pc, const PointLimits& lim, OutOfLimits policy,
                                     const std::string& name) {
    const LimitViolations v = find_out_of_limits(pc, lim);
    if (!v.any()) return v;
    const std::string msg = name + ": " + v.str(lim);
    LSF_CHECK(policy != OutOfLimits::Error, "%s; limits: DATA_CONFIG.POINT_VALUE_LIMITS (ON_VIOLATION: clip or drop "
              "accepts such files)", msg.c_str());
    const int64_t n = pc.size();
    const float m = float(lim.max_abs_xyz);
    const int ic = lim.intensity_column;
    if (policy == OutOfLimits::Clip) {
        for (int64_t i = 0; i < n; ++i) {
            float* p = pc.point(i);
            for (int c = 0; c < 3; ++c) p[c] = std::isnan(p[c]) ? 0.f : std::clamp(p[c], -m, m);
            if (ic >= 0 && ic < pc.dim)
                p[ic] = std::isnan(p[ic]) ? float(lim.intensity_min)
                                          : std::clamp(p[ic], float(lim.intensity_min), float(lim.intensity_max));
        }
        warn_once(name, msg + "; clipped into it");
        return v;
    }
    std::vector<char> keep(static_cast<size_t>(n));
    for (int64_t i = 0; i < n; ++i) keep[size_t(i)] = bad_column(pc.point(i), pc.dim, lim) < 0;
    keep_points(pc, keep);
    warn_once(name, msg + "; those points dropped");
    return v;
}

bool warn_once(const std::string& key, const std::string& msg) {
    static std::mutex mu;
    static std::set<std::string> seen;
    std::lock_guard<std::mutex> lock(mu);
    if (!seen.insert(key).second) return false;
    std::fprintf(stderr, "warning: %s\n", msg.c_str());
    std::fflush(stderr);
    return true;
}

}  // namespace lsf
