// Grouping and stacked multi-scale set abstraction (PointNet++ SA-MSG; OpenPCDet pointnet2_stack
// QueryAndGroup and StackSAModuleMSG, used by PV-RCNN's VoxelSetAbstraction and RoI-grid pooling),
// as functions over caller-owned parameters, composed of recorded ops (group_gather, concat, linear,
// batch_norm_relu, max): differentiable in the features and the MLP parameters, not in xyz.
// docs/point.md.
#pragma once
#include <cstdint>
#include <vector>

#include "lib/core/tensor.h"
#include "lib/point/ball_query.h"

namespace lsf::point {

// QueryAndGroup: (M, nsample, [3 +] C) = [xyz[idx] - centre (use_xyz), features[idx]], both zero for
// an empty ball. features (N, C) f32/f64 or undefined (then use_xyz must hold; the output is f32).
// The relative xyz is computed in f32 (as upstream) and converted to the features' dtype.
Tensor query_and_group(const Tensor& xyz, const std::vector<int64_t>& xyz_cnt, const Tensor& centres,
                       const std::vector<int64_t>& centre_cnt, const Tensor& features, const BallQueryResult& q,
                       bool use_xyz = true);

// One shared-MLP layer: 1x1 Conv2d without bias + BatchNorm2d + ReLU.
struct SharedMlpLayer {
    Tensor weight;                     // (Cout, Cin), the conv's (Cout, Cin, 1, 1)
    Tensor gamma, beta;                // (Cout)
    Tensor running_mean, running_var;  // (Cout), updated in training mode
};
struct SAScale {
    float radius = 0;
    int64_t nsample = 0;
    std::vector<SharedMlpLayer> mlp;   // first layer's Cin = 3 + C (use_xyz)
};

// StackSAModuleMSG (use_xyz, max_pool): per scale ball query + QueryAndGroup + shared MLP + max over
// nsample; the scales' outputs concatenated -> (M, sum of last Cout). BatchNorm over all M * nsample
// positions per channel (BatchNorm2d on (1, C, M, nsample)); PyTorch defaults momentum 0.1, eps 1e-5.
Tensor stack_sa_msg(const Tensor& xyz, const std::vector<int64_t>& xyz_cnt, const Tensor& centres,
                    const std::vector<int64_t>& centre_cnt, const Tensor& features, std::vector<SAScale>& scales,
                    bool training, double bn_momentum = 0.1, double bn_eps = 1e-5);

// stack_sa_msg in bounded memory (PV-RCNN's RoI-grid pooling groups 27,648 centres per frame): the
// first layer's 1x1 conv of [xyz[idx] - centre, features[idx]] is computed as
// W_xyz (xyz[idx] - centre) + (features W_f^T)[idx], so the (M, nsample, 3 + C) grouped input is
// never built (only (M * nsample, Cout) rows are); an empty ball still gives MLP(0). With training
// false (BatchNorm on running statistics, every row independent) the centres run in chunks of
// `chunk` (0: all at once; a pass has at least 16 grouped rows, where the f32 GEMM's row bits stop
// depending on the row count) with the same bits as one pass; in training all positions go through
// BatchNorm together, as upstream. Equal to stack_sa_msg up to float rounding (tested).
Tensor stack_sa_msg_fused(const Tensor& xyz, const std::vector<int64_t>& xyz_cnt, const Tensor& centres,
                          const std::vector<int64_t>& centre_cnt, const Tensor& features,
                          std::vector<SAScale>& scales, bool training, int64_t chunk = 0,
                          double bn_momentum = 0.1, double bn_eps = 1e-5);

}  // namespace lsf::point
