// Synthetic evaluation inputs: random KITTI-like label frames and a simulated detector that turns
// labels into results (misses, jittered boxes, heading flips, false positives, scores that fall
// with the box error). Used by `lsf bench eval`, by `lsf eval --write-jittered` (docs/eval.md) and
// by tests. Seeded; a frame's output depends only on (seed, frame index, its labels).
#pragma once
#include <cstdint>
#include <vector>

#include "lib/io/kitti_label.h"

namespace lsf::eval {

struct JitterParams {
    double miss_rate = 0.1;        // probability a labelled object gets no detection
    double fp_per_frame = 3.0;     // mean number of false positives per frame (Poisson)
    double sigma_xz = 0.15;        // metres, centre noise at 0 m, grows x(1 + depth / 40)
    double sigma_y = 0.05;         // metres
    double sigma_size = 0.05;      // relative (log-normal) size noise
    double sigma_yaw = 0.05;       // radians
    double flip_rate = 0.03;       // probability of a heading off by pi
    double sigma_px = 2.0;         // 2-D box corner noise, pixels
};

// Detections for one frame of labels (DontCare lines are skipped), with alpha and score.
std::vector<KittiObject> jitter_detections(const std::vector<KittiObject>& labels,
                                           const JitterParams& p, uint64_t seed, uint64_t frame);

// A random KITTI-like label frame: Cars, Pedestrians, Cyclists, a few Vans / Trucks and DontCare
// regions, with 2-D boxes from a pinhole camera (f = 721 px), truncation and occlusion.
std::vector<KittiObject> random_label_frame(uint64_t seed, uint64_t frame);

}  // namespace lsf::eval
