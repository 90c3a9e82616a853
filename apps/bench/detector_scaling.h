// `lsf bench detector --sweep` and `--threads-scaling` (docs/performance.md): the eval forward
// against voxel count over the sweep sources (apps/bench/sweep_sources.h), median and range per
// point, the log-log exponent, % of the FMA peak and time / floor of the dense 2-D MACs; and the
// forward and training step at 1 and 2 threads, interleaved repetition by repetition.
#pragma once
#include <functional>
#include <vector>

#include "apps/bench/bench_util.h"
#include "apps/bench/scaling.h"
#include "detectors/datasets/dataset.h"
#include "detectors/detector.h"

namespace lsf::bench {

// model in eval mode on every sweep cloud (points in the config's POINT_CLOUD_RANGE through
// test_set.finish_frame: the config's voxeliser, whose cap the caller raises). dense_macs: the
// forward's dense 2-D MACs (BEV backbone + head), the floor's work. real_dir: a KITTI
// training/velodyne folder or "". points / profiles: 0 = all.
void detector_sweep(det::Detector3D& model, const det::DetectionDataset& test_set, double dense_macs,
                    const std::string& real_dir, int reps, int points, int profiles, double fma_gflops, Report* rep);

// Forward (eval) and training step (forward + loss + backward) at 1 and at `threads` threads, A B A B.
void threads_scaling(det::Detector3D& model, const det::Batch& batch, const det::Batch& train_batch, int reps,
                     int threads, bool backward, Report* rep);

// `--ab-rounds N`: our BEV backbone + dense head against the PyTorch peer in N alternating rounds,
// A (ours: `reps` eval forwards, the median of the backbone_2d + dense_head stages) then B (peer():
// one run of benchmarks/dense_bev_torch.py, {forward median ms, ...} or {} when it failed). The
// ratio PyTorch / ours is taken per round; its median and range are reported.
struct AbResult {
    Spread ours, peer, ratio;  // ms, ms, PyTorch / ours
    int rounds = 0;
};
AbResult ab_dense_peer(det::Detector3D& model, const det::Batch& batch, int rounds, int reps,
                       const std::function<std::vector<double>()>& peer);

// `--vs-cfg B`: two detectors' eval forwards on the same frame (each through its own config's data
// processor), interleaved A B A B after one warm-up of each, so both see the same machine load. Per
// repetition the ratio A / B of the forward totals; per stage each side's median and range. For a
// PV-RCNN side its VoxelSetAbstraction::sample_keypoints (the forward's own FPS call) is also timed
// alone right after each of its forwards, on the same stacked points, and divided by that forward.
struct AbSide {
    std::vector<std::pair<std::string, std::vector<double>>> stages;  // seconds per repetition, "total" last
    std::vector<double> fps, fps_share;  // PV-RCNN only: FPS alone (s) and FPS / forward
    int64_t fps_points = 0, keypoints = 0;
};
struct AbDetectors {
    AbSide a, b;
    Spread ratio;  // forward A / forward B per repetition
};
AbDetectors ab_detectors(det::Detector3D& a, const det::Batch& batch_a, det::Detector3D& b, const det::Batch& batch_b,
                         int reps);

}  // namespace lsf::bench
