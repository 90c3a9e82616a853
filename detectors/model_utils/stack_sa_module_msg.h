// StackSAModuleMSG as a module (OpenPCDet pcdet/ops/pointnet2/pointnet2_stack/pointnet2_modules.py;
// docs/point.md): per radius a ball query, grouping with use_xyz and a shared MLP of 1x1 Conv2d (no
// bias) + BatchNorm2d (eps 1e-5, momentum 0.1) + ReLU, max-pooled over nsample; the radii's outputs
// concatenated. state_dict names as upstream: mlps.<k>.<3l>.weight (Conv2d, (Cout, Cin, 1, 1)),
// mlps.<k>.<3l + 1>.{weight, bias, running_mean, running_var, num_batches_tracked}. The forward is
// lib/point's stack_sa_msg_fused (first layer before grouping; centres chunked in eval mode).
// Init as upstream: kaiming_normal conv weights, BN weight 1, bias 0.
#pragma once
#include <memory>
#include <vector>

#include "lib/core/rng.h"
#include "lib/point/set_abstraction.h"
#include "nn/layers.h"
#include "nn/module.h"

namespace lsf::det {

class StackSAModuleMSG : public nn::Module {
public:
    // mlps[k] = [C_in, c1, c2, ...] without the 3 xyz channels (added here, use_xyz), as
    // build_local_aggregation_module passes them. C_in = 0: no features, only the xyz channels.
    // dtype: f64 for gradient checks.
    StackSAModuleMSG(const std::vector<double>& radii, const std::vector<int>& nsamples,
                     const std::vector<std::vector<int>>& mlps, Rng& rng, DType dtype = DType::f32);
    // xyz (N, 3) f32 stacked by xyz_cnt, new_xyz (M, 3) f32 stacked by new_cnt, features (N, C_in)
    // -> (M, out_channels()). chunk: centres per pass in eval mode (0: one pass; same bits).
    Tensor forward(const Tensor& xyz, const std::vector<int64_t>& xyz_cnt, const Tensor& new_xyz,
                   const std::vector<int64_t>& new_cnt, const Tensor& features, int64_t chunk = 0);
    int64_t out_channels() const { return out_channels_; }
    // The parameters as lib/point scales (handles shared with the modules' tensors).
    std::vector<point::SAScale> scales() const;

private:
    struct Layer {
        std::shared_ptr<nn::Conv2d> conv;
        std::shared_ptr<nn::BatchNorm2d> bn;
    };
    std::vector<double> radii_;
    std::vector<int> nsamples_;
    std::vector<std::vector<Layer>> layers_;  // [radius][layer]
    int64_t out_channels_ = 0;
};

}  // namespace lsf::det
