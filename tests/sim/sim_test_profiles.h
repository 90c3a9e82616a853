// Profiles for the simulator tests, written in C++ (the YAML reader lives in apps/): copies of
// the shipped data/sensors/kitti-like.yaml (uniform elevations) and waymo-like.yaml.
#pragma once
#include "lib/sim/sensor_profile.h"

namespace lsf::sim::profiles {

inline SimProfile kitti_like() {
    SimProfile p;
    p.sensor.name = "kitti-like";
    p.sensor.beams = 64;
    p.sensor.elevation_min_deg = -23.6;
    p.sensor.elevation_max_deg = 3.2;
    p.sensor.points_per_beam = 1863;
    p.sensor.mount_height = 1.73;
    p.sensor.min_range = 2.5;
    p.sensor.max_range = 120;
    p.sensor.range_noise_std = 0.02;
    p.sensor.dropout = 0.03;
    p.sensor.intensity_noise_std = 0.03;
    p.scene.label_fov_deg = {-45, 45};
    p.scene.label_max_range = 70;
    p.scene.classes = default_classes();
    p.scene.classes[0].count = {3, 14};
    return p;
}

inline SimProfile waymo_like() {
    SimProfile p;
    p.sensor.name = "waymo-like";
    p.sensor.beams = 64;
    p.sensor.elevation_min_deg = -17.6;
    p.sensor.elevation_max_deg = 2.4;
    p.sensor.points_per_beam = 2258;
    p.sensor.mount_height = 2.2;
    p.sensor.min_range = 1.0;
    p.sensor.max_range = 75;
    p.sensor.range_noise_std = 0.02;
    p.sensor.dropout = 0.05;
    p.scene.label_fov_deg = {-180, 180};
    p.scene.label_max_range = 75;
    p.scene.classes = default_classes();
    p.scene.classes[0] = ClassSpec{"Car", {8, 30}, {4.80, 0.40}, {2.11, 0.12}, {1.79, 0.12}};
    return p;
}

// No noise, no dropout: every ray is exactly on its beam and azimuth.
inline SimProfile exact(SimProfile p) {
    p.sensor.range_noise_std = 0;
    p.sensor.dropout = 0;
    p.sensor.intensity_noise_std = 0;
    p.sensor.min_range = 0.5;
    p.scene.roughness = 0;
    return p;
}

// The urban scene model with parametric vehicles on a profile (as data/sensors/*-urban.yaml).
inline SimProfile urban(SimProfile p) {
    p.scene.model = "urban";
    p.scene.vehicle_model = "parametric";
    p.scene.trees = {15, 40};
    return p;
}

}  // namespace lsf::sim::profiles
