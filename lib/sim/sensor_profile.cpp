// Defaults and validation of simulation profiles (docs/simulator.md).
#include "lib/sim/sensor_profile.h"

#include <algorithm>
#include <cmath>

#include "lib/core/check.h"

namespace lsf::sim {

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
}

ClassSpec default_class(const std::string& name) {
    ClassSpec c;
    c.name = name;
    if (name == "Car") {
        c.count = {4, 12};
        c.length = {3.89, 0.40};
        c.width = {1.62, 0.12};
        c.height = {1.53, 0.12};
    } else if (name == "Pedestrian") {
        c.count = {0, 6};
        c.length = {0.80, 0.15};
        c.width = {0.60, 0.10};
        c.height = {1.75, 0.12};
    } else if (name == "Cyclist") {
        c.count = {0, 3};
        c.length = {1.76, 0.20};
        c.width = {0.60, 0.10};
        c.height = {1.73, 0.10};
    } else {
        LSF_FAIL("unknown object class '%s' (the simulator builds Car, Pedestrian, Cyclist)", name.c_str());
    }
    return c;
}

std::vector<ClassSpec> default_classes() {
    return {default_class("Car"), default_class("Pedestrian"), default_class("Cyclist")};
}

static void check_pair(const std::array<int, 2>& v, const char* what, const std::string& where) {
    LSF_CHECK(v[0] >= 0 && v[1] >= v[0] && v[1] <= 1000,
              "%s: %s must be [min, max] with 0 <= min <= max <= 1000, got [%d, %d]", where.c_str(), what, v[0], v[1]);
}

static void check_size(const std::array<double, 2>& v, const char* what, const std::string& cls,
                       const std::string& where) {
    LSF_CHECK(v[0] > 0.05 && v[0] < 30 && v[1] >= 0 && v[1] < v[0],
              "%s: %s.%s must be [mean, std] with 0.05 < mean < 30 and 0 <= std < mean, got [%g, %g]", where.c_str(),
              cls.c_str(), what, v[0], v[1]);
}

void validate_profile(const SimProfile& p, const std::string& where) {
    const SensorSpec& s = p.sensor;
    const char* w = where.c_str();
    LSF_CHECK(s.beams >= 1 && s.beams <= 256, "%s: sensor.beams must be in [1, 256], got %d", w, s.beams);
    if (!s.elevation_list_deg.empty()) {
        LSF_CHECK(int(s.elevation_list_deg.size()) == s.beams,
                  "%s: sensor.elevation_deg lists %zu angles but sensor.beams is %d", w, s.elevation_list_deg.size(),
                  s.beams);
        std::vector<double> e = s.elevation_list_deg;
        std::sort(e.begin(), e.end());
        for (size_t i = 0; i < e.size(); ++i) {
            LSF_CHECK(e[i] > -89 && e[i] < 89, "%s: elevation %g deg out of (-89, 89)", w, e[i]);
            LSF_CHECK(i == 0 || e[i] > e[i - 1], "%s: elevation %g deg listed twice", w, e[i]);
        }
    } else {
        LSF_CHECK(s.elevation_min_deg > -89 && s.elevation_max_deg < 89 &&
                      (s.elevation_max_deg > s.elevation_min_deg || s.beams == 1),
                  "%s: sensor.elevation_deg needs -89 < min < max < 89, got [%g, %g]", w, s.elevation_min_deg,
                  s.elevation_max_deg);
    }
    LSF_CHECK(s.points_per_beam >= 8 && s.points_per_beam <= 100000,
              "%s: sensor.points_per_beam must be in [8, 100000], got %d", w, s.points_per_beam);
    double fov = s.azimuth_fov_deg[1] - s.azimuth_fov_deg[0];
    LSF_CHECK(fov > 0 && fov <= 360 && s.azimuth_fov_deg[0] >= -360 && s.azimuth_fov_deg[1] <= 360,
              "%s: sensor.azimuth_fov_deg must be [a, b] with 0 < b - a <= 360, got [%g, %g]", w, s.azimuth_fov_deg[0],
              s.azimuth_fov_deg[1]);
    LSF_CHECK(s.mount_height > 0.2 && s.mount_height < 10, "%s: sensor.mount_height must be in (0.2, 10) m, got %g", w,
              s.mount_height);
    LSF_CHECK(s.min_range >= 0 && s.max_range > s.min_range && s.max_range <= 500,
              "%s: sensor ranges need 0 <= min_range < max_range <= 500, got %g, %g", w, s.min_range, s.max_range);
    LSF_CHECK(s.range_noise_std >= 0 && s.range_noise_std < 1, "%s: sensor.range_noise_std must be in [0, 1), got %g",
              w, s.range_noise_std);
    LSF_CHECK(s.dropout >= 0 && s.dropout < 1, "%s: sensor.dropout must be in [0, 1), got %g", w, s.dropout);
    LSF_CHECK(s.intensity_noise_std >= 0 && s.intensity_noise_std < 1,
              "%s: sensor.intensity_noise_std must be in [0, 1), got %g", w, s.intensity_noise_std);

    const SceneSpec& c = p.scene;
    double lf = c.label_fov_deg[1] - c.label_fov_deg[0];
    LSF_CHECK(lf > 0 && lf <= 360, "%s: scene.label_fov_deg must be [a, b] with 0 < b - a <= 360, got [%g, %g]", w,
              c.label_fov_deg[0], c.label_fov_deg[1]);
    LSF_CHECK(c.label_max_range > 5 && c.label_max_range <= 300,
              "%s: scene.label_max_range must be in (5, 300], got %g", w, c.label_max_range);
    for (size_t i = 0; i < c.classes.size(); ++i) {
        const ClassSpec& k = c.classes[i];
        default_class(k.name);  // throws for an unknown class
        for (size_t j = 0; j < i; ++j)
            LSF_CHECK(c.classes[j].name != k.name, "%s: class %s listed twice", w, k.name.c_str());
        check_pair(k.count, (k.name + ".count").c_str(), where);
        check_size(k.length, "length", k.name, where);
        check_size(k.width, "width", k.name, where);
        check_size(k.height, "height", k.name, where);
    }
    check_pair(c.buildings, "scene.clutter.buildings", where);
    check_pair(c.walls, "scene.clutter.walls", where);
    check_pair(c.poles, "scene.clutter.poles", where);
    check_pair(c.trees, "scene.clutter.trees", where);
    LSF_CHECK(c.parked_fraction >= 0 && c.parked_fraction <= 1, "%s: scene.parked_fraction must be in [0, 1], got %g",
              w, c.parked_fraction);
    LSF_CHECK(c.slope_deg_max >= 0 && c.slope_deg_max <= 10,
              "%s: scene.ground.slope_deg_max must be in [0, 10], got %g", w, c.slope_deg_max);
    LSF_CHECK(c.roughness >= 0 && c.roughness <= 0.5, "%s: scene.ground.roughness must be in [0, 0.5] m, got %g", w,
              c.roughness);
}

std::vector<double> beam_elevations(const SensorSpec& s) {
    std::vector<double> e;
    if (!s.elevation_list_deg.empty()) {
        for (double d : s.elevation_list_deg) e.push_back(d * kDeg);
        std::sort(e.begin(), e.end(), [](double a, double b) { return a > b; });
    } else if (s.beams == 1) {
        e.push_back(0.5 * (s.elevation_min_deg + s.elevation_max_deg) * kDeg);
    } else {
        for (int b = 0; b < s.beams; ++b)
            e.push_back((s.elevation_max_deg - b * (s.elevation_max_deg - s.elevation_min_deg) / (s.beams - 1)) * kDeg);
    }
    return e;
}

std::vector<double> ray_azimuths(const SensorSpec& s) {
    const double pi = 3.14159265358979323846;
    double a = s.azimuth_fov_deg[0], b = s.azimuth_fov_deg[1];
    std::vector<double> az;
    if (b - a >= 360.0 - 1e-9) {
        int n = s.points_per_beam;
        for (int k = 0; k < n; ++k) {
            double v = 2 * pi * k / n;
            az.push_back(v > pi ? v - 2 * pi : v);  // 0 .. pi, then -pi .. 0 (counter-clockwise)
        }
    } else {
        int n = std::max(1, int(std::lround(s.points_per_beam * (b - a) / 360.0)));
        for (int k = 0; k < n; ++k) {
            double v = (a + (k + 0.5) * (b - a) / n) * kDeg;
            while (v > pi) v -= 2 * pi;
            while (v <= -pi) v += 2 * pi;
            az.push_back(v);
        }
    }
    return az;
}

}  // namespace lsf::sim
