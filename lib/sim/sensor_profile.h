// A simulated world = a spinning LiDAR (SensorSpec) + street-scene statistics (SceneSpec), as the
// profile YAML of docs/simulator.md describes them. The YAML reader lives in apps/sensor_profile_yaml.*
// (lib/ does not use yaml-cpp); this file holds the typed profile, its documented defaults and
// its validation. Shipped profiles: data/sensors/{waymo,kitti,nuscenes}-like.yaml (paper Table I).
#pragma once
#include <array>
#include <string>
#include <vector>

namespace lsf::sim {

struct SensorSpec {
    std::string name = "custom";
    int beams = 64;                    // 1..256 (the ring file stores a uint8)
    double elevation_min_deg = -24.9;  // uniform elevations over [min, max] ...
    double elevation_max_deg = 2.0;
    std::vector<double> elevation_list_deg;  // ... unless listed (size = beams, any order)
    int points_per_beam = 2048;              // azimuth steps over a full 360 deg turn
    std::array<double, 2> azimuth_fov_deg{-180.0, 180.0};
    double mount_height = 1.73;                 // sensor origin above the ground at (0, 0), m
    double min_range = 1.0, max_range = 100.0;  // m; returns outside are lost
    double range_noise_std = 0.0;               // Gaussian noise along the ray, m
    double dropout = 0.0;                       // fraction of rays lost at random
    double intensity_noise_std = 0.0;           // additive noise on reflectivity * cos(incidence)
};

// Per-class object statistics: counts are [min, max] per frame inside the labelled FOV; sizes
// are [mean, std] in metres.
struct ClassSpec {
    std::string name;  // Car, Pedestrian or Cyclist (shape builders)
    std::array<int, 2> count{0, 0};
    std::array<double, 2> length{0, 0}, width{0, 0}, height{0, 0};
};

struct SceneSpec {
    std::array<double, 2> label_fov_deg{-180.0, 180.0};  // azimuth of the box centre, deg
    double label_max_range = 80.0;                       // objects are placed (and labelled) within this, m
    std::vector<ClassSpec> classes;                      // default: Car, Pedestrian, Cyclist (KITTI sizes)
    std::array<int, 2> buildings{2, 8}, walls{0, 4}, poles{5, 20}, trees{5, 20};
    double parked_fraction = 0.4;  // cars in parked rows rather than driving lanes
    double slope_deg_max = 2.0;    // ground plane tilt, uniform in [-max, max] per axis
    double roughness = 0.03;       // std of the ground height per return, m
};

struct SimProfile {
    SensorSpec sensor;
    SceneSpec scene;
};

// The default class list (KITTI statistics, docs/simulator.md) and one class's default sizes.
std::vector<ClassSpec> default_classes();
ClassSpec default_class(const std::string& name);  // throws for classes without a shape

// Throws lsf::Error (naming `where`, e.g. the profile file) when a field is out of range.
void validate_profile(const SimProfile& p, const std::string& where);

// Beam elevations in radians, index 0 = highest beam (the ring index), strictly decreasing.
std::vector<double> beam_elevations(const SensorSpec& s);
// Azimuths (radians, (-pi, pi]) of one beam's rays in firing order. A full turn starts at 0 and
// turns counter-clockwise (as a raw KITTI scan); a partial FOV [a, b] is swept from a to b.
std::vector<double> ray_azimuths(const SensorSpec& s);

}  // namespace lsf::sim
