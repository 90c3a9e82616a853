// Stacked ball query (PointNet++; OpenPCDet pointnet2_stack ball_query): for every centre, the first
// `nsample` points of its frame (in storage order) with squared distance d2 < radius^2 (strict, in
// float, OpenPCDet's expression), the remaining slots padded with the first hit. A centre without a
// hit is an empty ball: its row is all 0 and its flag set. The fast path indexes each frame's points
// in a uniform grid (cell >= radius, 3x3x3 neighbour cells) and returns exactly the brute-force
// result. docs/point.md.
#pragma once
#include <cstdint>
#include <vector>

#include "lib/core/tensor.h"

namespace lsf::point {

struct BallQueryResult {
    Tensor idx;    // (M, nsample) i32: indices local to the centre's frame (as OpenPCDet)
    Tensor empty;  // (M) u8: 1 where the ball holds no point (idx row 0)
};

// xyz (N, 3) f32 stacked by xyz_cnt; centres (M, 3) f32 stacked by centre_cnt (same frame count).
BallQueryResult ball_query(const Tensor& xyz, const std::vector<int64_t>& xyz_cnt, const Tensor& centres,
                           const std::vector<int64_t>& centre_cnt, float radius, int64_t nsample);
// The O(N * M) loop of OpenPCDet's kernel: the oracle of the fast path.
BallQueryResult ball_query_reference(const Tensor& xyz, const std::vector<int64_t>& xyz_cnt, const Tensor& centres,
                                     const std::vector<int64_t>& centre_cnt, float radius, int64_t nsample);

// Global (stacked) row of every grouped slot: (M * nsample) i64, -1 for the slots of empty balls
// (the input of group_gather).
Tensor ball_query_global_index(const BallQueryResult& q, const std::vector<int64_t>& xyz_cnt,
                               const std::vector<int64_t>& centre_cnt);

}  // namespace lsf::point
