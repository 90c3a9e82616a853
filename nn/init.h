// Parameter initialisers (torch.nn.init), drawing from lsf::Rng so runs are reproducible on every
// platform. Values are drawn in row-major order, one draw per element. PyTorch's layer defaults:
// Linear/Conv weight = kaiming_uniform_(a = sqrt(5)), i.e. U(-1/sqrt(fan_in), 1/sqrt(fan_in)); bias
// U(-1/sqrt(fan_in), 1/sqrt(fan_in)); fan_in = size(1) * receptive field (so ConvTranspose2d, whose
// weight is (C_in, C_out, kh, kw), uses C_out * kh * kw, exactly like PyTorch).
#pragma once
#include <cstdint>
#include <utility>

#include "lib/core/rng.h"
#include "lib/core/tensor.h"

namespace lsf::nn {

// (fan_in, fan_out) of a weight (torch.nn.init._calculate_fan_in_and_fan_out); needs dim >= 2.
std::pair<int64_t, int64_t> fan_in_and_fan_out(const Tensor& w);

void uniform_(Tensor& t, double lo, double hi, Rng& rng);
void normal_(Tensor& t, double mean, double std, Rng& rng);
void constant_(Tensor& t, double value);
// He init in fan_in mode for leaky_relu with negative slope a: gain = sqrt(2 / (1 + a^2)).
void kaiming_uniform_(Tensor& w, double a, Rng& rng);    // U(-b, b), b = gain * sqrt(3 / fan_in)
void kaiming_normal_(Tensor& w, double a, Rng& rng);     // N(0, gain / sqrt(fan_in))
void xavier_uniform_(Tensor& w, double gain, Rng& rng);  // b = gain * sqrt(6 / (fan_in + fan_out))
void xavier_normal_(Tensor& w, double gain, Rng& rng);   // std = gain * sqrt(2 / (fan_in + fan_out))

}  // namespace lsf::nn
