// Global (whole-scene) augmentations: random flip along x (y -> -y), along y (x -> -x), rotation
// about z and uniform scaling, in OpenPCDet's order (augmentor_utils.random_flip_along_x/_y,
// global_rotation, global_scaling; docs/detectors.md), then heading = limit_period(h, 0.5, 2 pi).
// The drawn values come back as a GlobalParams record that apply_global() replays exactly, so
// the teacher view and every student candidate of one frame share one global transform
// (docs/method.md).
#pragma once
#include <array>

#include "lib/augment/aug_frame.h"
#include "lib/core/rng.h"

namespace lsf::augment {

struct GlobalAugConfig {
    bool flip_x = true;                                                         // p 0.5 each
    bool flip_y = false;                                                        // on for Waymo general, off for KITTI
    std::array<double, 2> rotation{-0.78539816339744831, 0.78539816339744831};  // rad, U(lo, hi)
    std::array<double, 2> scaling{0.95, 1.05};                                  // U(lo, hi)
};

struct GlobalParams {
    bool flip_x = false, flip_y = false;
    double rotation = 0;  // radians about +z
    double scale = 1;
};

// Draws in a fixed order: flip_x, flip_y, rotation, scale (a disabled step draws nothing).
GlobalParams draw_global(const GlobalAugConfig& cfg, Rng& rng);
// Applies p to points (x, y, z; other columns untouched) and boxes.
void apply_global(const GlobalParams& p, AugFrame* f);
// The same transform on a bare point cloud / box list (for views without boxes).
void apply_global(const GlobalParams& p, PointCloud* pc);
void apply_global(const GlobalParams& p, std::vector<Box3D>* boxes);

}  // namespace lsf::augment
