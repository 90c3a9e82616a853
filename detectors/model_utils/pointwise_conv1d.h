// nn.Conv1d(C_in, C_out, kernel_size=1) as OpenPCDet's ROI heads use it on (N, C, 1) tensors: the
// weight keeps PyTorch's (C_out, C_in, 1) shape (so state_dict shapes match pcdet checkpoints) and
// the forward is a linear map of (N, C_in) rows. Init: PyTorch's Conv1d default (kaiming_uniform
// a = sqrt 5, bias U(+-1/sqrt(fan_in))); heads re-initialise (xavier_normal, bias 0).
#pragma once
#include "lib/core/rng.h"
#include "nn/module.h"

namespace lsf::det {

class PointwiseConv1d : public nn::Layer {
public:
    PointwiseConv1d(int64_t in_channels, int64_t out_channels, bool bias, Rng& rng);
    Tensor forward(const Tensor& x) override;  // (N, C_in) -> (N, C_out)
    int64_t in_channels, out_channels;
    Tensor weight, bias;  // (C_out, C_in, 1), (C_out) or undefined
};

}  // namespace lsf::det
