// PointwiseConv1d: see pointwise_conv1d.h.
#include "detectors/model_utils/pointwise_conv1d.h"

#include <cmath>

#include "lib/ops/ops.h"
#include "nn/init.h"

namespace lsf::det {

PointwiseConv1d::PointwiseConv1d(int64_t ci, int64_t co, bool has_bias, Rng& rng)
    : nn::Layer("Conv1d"), in_channels(ci), out_channels(co) {
    LSF_CHECK(ci > 0 && co > 0, "Conv1d(%lld, %lld): invalid sizes", (long long)ci, (long long)co);
    weight = register_parameter("weight", Tensor::zeros({co, ci, 1}));
    nn::kaiming_uniform_(weight, std::sqrt(5.0), rng);
    if (has_bias) {
        bias = register_parameter("bias", Tensor::zeros({co}));
        const double bound = 1.0 / std::sqrt(double(ci));
        nn::uniform_(bias, -bound, bound, rng);
    }
}

Tensor PointwiseConv1d::forward(const Tensor& x) {
    LSF_CHECK(x.dim() == 2 && x.size(1) == in_channels, "Conv1d(%lld -> %lld): expected (N, %lld), got %s",
              (long long)in_channels, (long long)out_channels, (long long)in_channels, x.str().c_str());
    return linear(x, reshape(weight, {out_channels, in_channels}), bias);
}

}  // namespace lsf::det
