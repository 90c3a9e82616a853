// StackSAModuleMSG as a module (OpenPCDet pcdet/ops/pointnet2/pointnet2_stack/pointnet2_modules.py,
// use_xyz True, max_pool): the parameters of lib/point's stack_sa_msg owned with OpenPCDet's
// state_dict names, mlps.<radius>.<3 l> = Conv2d 1x1 without bias (weight (C_out, C_in, 1, 1)),
// mlps.<radius>.<3 l + 1> = BatchNorm2d (PyTorch defaults: eps 1e-5, momentum 0.1), <3 l + 2> = ReLU.
// Init as its init_weights: kaiming_normal_ convs, BN weight 1 / bias 0. Used by PV-RCNN's
// VoxelSetAbstraction (one per feature source). docs/point.md, docs/detectors.md.
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#include "lib/core/rng.h"
#include "nn/layers.h"

namespace lsf::det {

class StackSAModuleMSG : public nn::Module {
public:
    // mlps[k] = [C_in, widths...] per radius, C_in without the 3 relative coordinates (added here,
    // as upstream's `mlp_spec[0] += 3`).
    StackSAModuleMSG(const std::vector<double>& radii, const std::vector<int>& nsamples,
                     const std::vector<std::vector<int>>& mlps, Rng& rng, DType dtype = DType::f32);
    // xyz (N, 3) f32 stacked by frame (xyz_cnt), new_xyz (M, 3) f32 (new_cnt), features (N, C_in) in
    // the module's dtype or undefined when C_in = 0 -> (M, sum of the last widths). Training mode: batch
    // statistics over M * nsample positions; the running estimates and num_batches_tracked move.
    Tensor forward(const Tensor& xyz, const std::vector<int64_t>& xyz_cnt, const Tensor& new_xyz,
                   const std::vector<int64_t>& new_cnt, const Tensor& features);
    int64_t out_channels() const { return c_out_; }

private:
    std::vector<double> radii_;
    std::vector<int> nsamples_;
    int64_t c_in_ = 0, c_out_ = 0;
    std::shared_ptr<nn::ModuleList<nn::Sequential>> mlps_;
};

}  // namespace lsf::det
