// Random object scaling, ROS (ST3D augmentor_utils.scale_pre_object; docs/method.md): each GT box
// and the points inside it are scaled by one factor s ~ U(lo, hi) about the box's bottom centre
// (the object stays on the ground); of 50 draws the first that keeps the box free of every other
// box (BEV IoU 0) is used, else the box is left alone. When s > 1, background points that end up
// inside the grown box are deleted.
#pragma once
#include <array>

#include "lib/augment/aug_frame.h"
#include "lib/core/rng.h"

namespace lsf::augment {

struct ObjectScalingConfig {
    std::array<double, 2> range{0.75, 1.05};  // the reference code's ROS baseline; ST3D W->K [0.7, 0.95]
    int tries = 50;
};

// Returns the number of boxes scaled.
int random_object_scaling(const ObjectScalingConfig& cfg, Rng& rng, AugFrame* f);

}  // namespace lsf::augment
