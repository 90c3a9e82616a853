// Random object scaling, ROS (ST3D augmentor_utils.scale_pre_object; docs/method.md): each GT box
// and the points inside it are scaled by one factor s ~ U(lo, hi) about the box's bottom centre
// (the object stays on the ground); of 50 draws the first that keeps the box free of every other
// box (BEV IoU 0) is used, else the box is left alone. When s > 1, background points that end up
// inside the grown box are deleted.
// SN, statistical normalisation (Wang et al., "Train in Germany, test in the USA", CVPR 2020; ST3D
// augmentor_utils.normalize_object_size): every box gets l, w, h += (dl, dw, dh), the target
// domain's mean size minus the source's, its points scaled per axis in the box frame about the
// bottom centre; no draw. A box whose size would not stay positive is removed from the GT (its
// points stay); when a residual is positive, points of other boxes or the background that end up
// inside the grown box are deleted (upstream's mask xor).
// Both apply to the boxes of `classes` only (OpenPCDet's gt_boxes_mask); empty = every box.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "lib/augment/aug_frame.h"
#include "lib/core/rng.h"

namespace lsf::augment {

struct ObjectScalingConfig {
    std::array<double, 2> range{0.75, 1.05};  // the reference code's ROS baseline; ST3D W->K [0.7, 0.95]
    int tries = 50;
    std::vector<std::string> classes;  // boxes scaled; empty = every box (the others still collide)
};

// Returns the number of boxes scaled. Draws tries at most per box of `classes`, nothing for others.
int random_object_scaling(const ObjectScalingConfig& cfg, Rng& rng, AugFrame* f);

struct ObjectSizeConfig {
    std::array<double, 3> size_res{-0.16, -0.15, -0.06};  // m (dl, dw, dh); ST3D Waymo -> nuScenes
    std::vector<std::string> classes;                     // boxes normalised; empty = every box
};

// Returns the number of boxes resized (removed boxes not counted).
int normalize_object_size(const ObjectSizeConfig& cfg, AugFrame* f);

// True when `name` is one of `classes` or `classes` is empty (the kernels' box filter).
bool box_selected(const std::vector<std::string>& classes, const std::string& name);

}  // namespace lsf::augment
