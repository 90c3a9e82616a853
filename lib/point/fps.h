// Farthest point sampling over stacked frames (PointNet++; OpenPCDet pointnet2_stack
// farthest_point_sample as PV-RCNN's VoxelSetAbstraction calls it, one frame at a time): start at
// index 0, squared Euclidean distance in float, running minimum initialised to 1e10, the next point
// is the argmax of the running minimum. Frames with fewer points than requested repeat their first
// n picks cyclically (VoxelSetAbstraction's `non_empty.repeat(times)`). docs/point.md.
#pragma once
#include <cstdint>
#include <vector>

#include "lib/core/tensor.h"

namespace lsf::point {

// Which of several equal maxima is taken. OpenPCDet's CUDA kernel (one block of
// T = 2^floor(log2 n) threads, capped at 1024; thread t scans k = t, t + T, ...; a tree reduction
// that keeps the left operand on ties) takes, among the tied k, the one with the smallest
// bit-reversed (k mod T) (log2 T bits), then the smallest k: `openpcdet_cuda`. `lowest_index`
// takes the smallest k.
enum class FpsTie { openpcdet_cuda, lowest_index };

// xyz (N, 3) f32 = frames stacked, frame_cnt[b] points each (all > 0) -> (B * npoint) i64
// indices into the stacked xyz, frame b's at [b * npoint, (b + 1) * npoint).
// Several frames run in parallel, one thread each. One frame is split over threads only with at least
// `min_points_per_thread` points per thread: each pick then costs two barriers, which on a loaded
// machine (threads descheduled) costs far more than it saves (docs/point.md, measured).
Tensor farthest_point_sample(const Tensor& xyz, const std::vector<int64_t>& frame_cnt, int64_t npoint,
                             FpsTie tie = FpsTie::openpcdet_cuda, int64_t min_points_per_thread = 262144);
// The plain-loop reference (one frame at a time, one thread): same result bit for bit.
Tensor farthest_point_sample_reference(const Tensor& xyz, const std::vector<int64_t>& frame_cnt, int64_t npoint,
                                       FpsTie tie = FpsTie::openpcdet_cuda);

// OpenPCDet's opt_n_threads(n): the CUDA block size its FPS launcher picks for n points.
int64_t fps_cuda_block_size(int64_t n);

}  // namespace lsf::point
