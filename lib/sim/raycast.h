// First-hit ray casting from the sensor origin into a Scene (docs/simulator.md).
// Every ray starts at (0, 0, 0), so solids are culled by azimuth sector (each sector lists the
// solids whose angular footprint overlaps it, nearest first, so the search stops once the next
// solid cannot be closer than the current hit) and by an elevation interval. Intersections are
// analytic: slab test for yaw-rotated boxes, quadratic + slabs for vertical capped cylinders,
// and the (sloped) ground plane.
#pragma once
#include <cstdint>
#include <vector>

#include "lib/sim/scene.h"

namespace lsf::sim {

struct Ray {
    double dx = 1, dy = 0, dz = 0;  // unit direction
    double tan_el = 0;              // dz / |(dx, dy)|
    int sector = 0;                 // RayCaster::sector_of(azimuth)
};

struct RayHit {
    double t = 0;              // distance along the ray, m
    int32_t prim = -2;         // primitive index; -1 = ground; -2 = no hit
    double cos_incidence = 1;  // |normal . direction|
};

class RayCaster {
public:
    explicit RayCaster(const Scene& scene, int n_sectors = 4096);

    int sector_of(double azimuth) const;  // azimuth in radians, any value
    Ray make_ray(double azimuth, double elevation) const;

    // The first hit in (0, t_max]; the ground plane is raised by ground_dz for this ray
    // (roughness). Occlusion is exact: the nearest surface wins.
    RayHit cast(const Ray& r, double t_max, double ground_dz) const;
    // Objects (Scene::objects indices, sorted, unique) whose solids the ray crosses within t_max,
    // ignoring occlusion: the denominator of the visible fraction.
    void crossed_objects(const Ray& r, double t_max, std::vector<int32_t>* out) const;

private:
    struct Cull {
        double rho_min = 0;             // horizontal distance from the origin to the footprint
        double tan_lo = 0, tan_hi = 0;  // elevation interval (tangents) the solid can cover
    };
    bool intersect(int32_t i, const Ray& r, double* t, double* cos_inc) const;

    const Scene& scene_;
    int n_sectors_;
    std::vector<Cull> cull_;
    std::vector<int64_t> all_begin_, obj_begin_;  // (n_sectors + 1) offsets
    std::vector<int32_t> all_, obj_;              // solid indices per sector, nearest first
};

}  // namespace lsf::sim
