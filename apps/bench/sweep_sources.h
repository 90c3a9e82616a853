// The input frames of the voxel-count sweeps (`lsf bench sparse --sweep`, `lsf bench detector
// --sweep`): one simulated frame of every shipped sensor profile (data/sensors/*.yaml, lib/sim,
// in memory) and the first real KITTI scan under a data root when present (a message says when it
// is absent). Points are (n, 4) x y z intensity.
#pragma once
#include <string>
#include <vector>

namespace lsf::bench {

struct SweepSource {
    std::string name;
    std::vector<float> points;
};

// real_velodyne_dir: a KITTI training/velodyne folder (skipped with a message when absent or empty).
std::vector<SweepSource> sweep_sources(const std::string& real_velodyne_dir, int max_profiles = 1 << 30);

}  // namespace lsf::bench
