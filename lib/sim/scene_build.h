// Shared pieces of the scene generators (scene.cpp: the "simple" street, scene_urban.cpp: the
// "urban" one; docs/simulator.md): occupied footprints with an oriented-rectangle overlap test,
// the labelled field of view, the functions that append yaw-rotated boxes and vertical cylinders
// to a Scene, and the placement of one object (footprint check, object, solids).
#pragma once
#include <cmath>
#include <vector>

#include "lib/core/rng.h"
#include "lib/sim/scene.h"
#include "lib/sim/vehicle.h"

namespace lsf::sim::detail {

constexpr double kPi = 3.14159265358979323846;

// An occupied footprint: oriented rectangle (centre, half sizes, yaw) over a height range.
struct Footprint {
    double cx, cy, hx, hy, yaw, z0, z1;
};

bool rects_overlap(const Footprint& a, const Footprint& b, double margin);
// f keeps `margin` clear of every footprint in `occupied`.
bool is_free(const std::vector<Footprint>& occupied, const Footprint& f, double margin);

// The azimuth of (x, y) lies in spec.label_fov_deg (always true for a full turn).
bool in_label_fov(const SceneSpec& spec, double x, double y);

// A box given in the local frame of (cx, cy, yaw): x in [lx0, lx1], y in [ly0, ly1].
Primitive& add_box(Scene* s, int obj, float refl, double cx, double cy, double yaw, double lx0, double lx1,
                   double ly0, double ly1, double z0, double z1);
Primitive& add_cylinder(Scene* s, int obj, float refl, double cx, double cy, double r, double z0, double z1);

// The original box-model shape of scene->objects[obj] (Car, Pedestrian, Cyclist) inside its box.
void add_object_shape(Scene* scene, int obj, lsf::Rng& rng);

// Adds object o with footprint f when f keeps 0.3 m clear of `occupied` (else false, nothing
// changes): f joins `occupied`, o joins scene->objects, and its solids follow, the parametric
// `vehicle` for a Car under spec.vehicle_model "parametric", else the box model.
bool add_object_if_free(Scene* scene, std::vector<Footprint>* occupied, const Footprint& f, const SceneObject& o,
                        const SceneSpec& spec, const VehicleShape& vehicle, lsf::Rng& rng);

}  // namespace lsf::sim::detail
