// Linear, ReLU and Dropout (torch.nn.Linear / ReLU / Dropout; see layers.h).
#include <cmath>

#include "lib/ops/ops.h"
#include "nn/init.h"
#include "nn/layers.h"

namespace lsf::nn {

Linear::Linear(int64_t in, int64_t out, bool has_bias, Rng& rng, DType dtype)
    : Layer("Linear"), in_features(in), out_features(out) {
    LSF_CHECK(in > 0 && out > 0, "Linear(%lld, %lld): sizes must be positive", (long long)in, (long long)out);
    weight = register_parameter("weight", Tensor::zeros({out, in}, dtype));
    if (has_bias) bias = register_parameter("bias", Tensor::zeros({out}, dtype));
    reset_parameters(rng);
}

void Linear::reset_parameters(Rng& rng) {
    kaiming_uniform_(weight, std::sqrt(5.0), rng);
    if (bias.defined()) {
        const double bound = 1.0 / std::sqrt(double(in_features));
        uniform_(bias, -bound, bound, rng);
    }
}

Tensor Linear::forward(const Tensor& x) {
    LSF_CHECK(x.dim() >= 1 && x.size(-1) == in_features, "Linear(%lld -> %lld): expected input (..., %lld), got %s",
              (long long)in_features, (long long)out_features, (long long)in_features, x.str().c_str());
    if (x.dim() == 2) return linear(x, weight, bias);
    Shape out_shape = x.shape();
    out_shape.back() = out_features;
    return reshape(linear(reshape(x, {-1, in_features}), weight, bias), out_shape);
}

Tensor ReLU::forward(const Tensor& x) { return relu(x); }

Tensor Dropout::forward(const Tensor& x) {
    LSF_CHECK(p >= 0.0 && p < 1.0, "Dropout: p must be in [0, 1), got %g", p);
    if (!is_training() || p == 0.0) return x;
    return dropout(x, p, true, rng.next_u64());
}

}  // namespace lsf::nn
