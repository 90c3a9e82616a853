// Parametric vehicle bodies for the LiDAR simulator (docs/simulator.md, "vehicles: parametric"):
// four types (sedan, hatchback, SUV, van) with per-instance proportions; a body with rounded
// plan corners and a rounded shoulder, a stepped glass greenhouse (rays hitting glass are
// lost with the profile's glass_dropout, as windows are holes in real scans), an opaque roof
// and B-pillar, and wheels that stand slightly proud of the skirt in the wheel arches. Every
// solid lies inside the object's box and touches all six of its faces (a tight label box).
#pragma once
#include <cstdint>

#include "lib/core/rng.h"
#include "lib/sim/scene.h"

namespace lsf::sim {

enum class VehicleType : uint8_t { kSedan = 0, kHatchback = 1, kSuv = 2, kVan = 3 };
const char* vehicle_type_name(VehicleType t);

struct VehicleShape {
    VehicleType type = VehicleType::kSedan;
    double l = 4, w = 1.7, h = 1.5;  // the label box, m
    double belt = 0.55;              // shoulder line, fraction of h
    double hood = 0.28, tail = 0.2;  // bonnet and boot length, fraction of l
    double rake_front = 0.3, rake_rear = 0.2;  // windscreen / rear-window run per glass step, m
    double wheel_r = 0.32;
    float paint = 0.5f;
};

// Samples a type from spec.vehicle_mix and a size from the Car class statistics scaled by the
// type (hatchback shorter, SUV and van taller), then the type's proportions.
VehicleShape sample_vehicle(const SceneSpec& spec, const ClassSpec& car, lsf::Rng& rng);

// Appends the solids of vehicle `obj` (box = its label box, bottom face on the ground).
void add_vehicle(Scene* scene, int obj, const Box3D& box, const VehicleShape& v, double glass_dropout);

}  // namespace lsf::sim
