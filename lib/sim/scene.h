// Generated street scenes for the LiDAR simulator (docs/simulator.md): a sloped ground
// plane, a road with driving lanes, parked rows and sidewalks, buildings, walls, poles, trees,
// and labelled objects built from several solids (car = body + cabin + wheels, pedestrian =
// legs + torso + head, cyclist = bike + rider). Solids are yaw-rotated boxes and vertical
// capped cylinders, so the ray caster (raycast.h) intersects them analytically.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "lib/geometry/box.h"
#include "lib/sim/sensor_profile.h"

namespace lsf::sim {

struct Primitive {
    enum Kind : uint8_t { kBox = 0, kCylinder = 1 };
    Kind kind = kBox;
    int32_t object = -1;        // index into Scene::objects; -1 = clutter (buildings, trees ...)
    float reflectivity = 0.3f;  // 0..1, times cos(incidence) gives the intensity
    double cx = 0, cy = 0;      // footprint centre, LiDAR frame
    double z0 = 0, z1 = 0;      // vertical extent
    double hx = 0, hy = 0;      // box: half length along cos/sin yaw, half width across
    double cos_yaw = 1, sin_yaw = 0;
    double radius = 0;  // cylinder
};

struct SceneObject {
    std::string type;       // Car, Pedestrian, Cyclist
    Box3D box;              // LiDAR frame; encloses all of the object's primitives
    bool labelled = false;  // centre inside the labelled FOV (written to label_2)
};

struct Scene {
    std::vector<SceneObject> objects;
    std::vector<Primitive> prims;
    double ground_a = 0, ground_b = 0, ground_c = -1.73;  // ground z = a*x + b*y + c
    float ground_reflectivity = 0.2f;

    double ground_z(double x, double y) const { return ground_a * x + ground_b * y + ground_c; }
};

// The scene of one frame; depends only on the profile and the seed.
Scene generate_scene(const SimProfile& profile, uint64_t seed);

}  // namespace lsf::sim
