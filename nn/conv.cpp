// Conv2d, ConvTranspose2d and ZeroPad2d (torch.nn spellings; see layers.h). The arithmetic is the
// conv2d / conv_transpose2d / concat primitives of lib/ops; this file owns shapes, names and init.
#include <cmath>

#include "lib/ops/ops.h"
#include "nn/init.h"
#include "nn/layers.h"

namespace lsf::nn {
namespace {
void check_conv_args(const char* what, int64_t ci, int64_t co, int k, int s, int p) {
    LSF_CHECK(ci > 0 && co > 0 && k > 0 && s > 0 && p >= 0,
              "%s(%lld, %lld, kernel %d, stride %d, padding %d): invalid arguments", what, (long long)ci, (long long)co,
              k, s, p);
}
}  // namespace

Conv2d::Conv2d(int64_t ci, int64_t co, int k, int s, int p, bool has_bias, Rng& rng, DType dtype)
    : Layer("Conv2d"), in_channels(ci), out_channels(co), kernel_size(k), stride(s), padding(p) {
    check_conv_args("Conv2d", ci, co, k, s, p);
    weight = register_parameter("weight", Tensor::zeros({co, ci, k, k}, dtype));
    if (has_bias) bias = register_parameter("bias", Tensor::zeros({co}, dtype));
    reset_parameters(rng);
}

void Conv2d::reset_parameters(Rng& rng) {
    kaiming_uniform_(weight, std::sqrt(5.0), rng);
    if (bias.defined()) {
        const double bound = 1.0 / std::sqrt(double(fan_in_and_fan_out(weight).first));
        uniform_(bias, -bound, bound, rng);
    }
}

Tensor Conv2d::forward(const Tensor& x) {
    LSF_CHECK(x.dim() == 4 && x.size(1) == in_channels, "Conv2d(%lld -> %lld): expected input (B, %lld, H, W), got %s",
              (long long)in_channels, (long long)out_channels, (long long)in_channels, x.str().c_str());
    return conv2d(x, weight, bias, stride, padding);
}

ConvTranspose2d::ConvTranspose2d(int64_t ci, int64_t co, int k, int s, int p, bool has_bias, Rng& rng, DType dtype)
    : Layer("ConvTranspose2d"), in_channels(ci), out_channels(co), kernel_size(k), stride(s), padding(p) {
    check_conv_args("ConvTranspose2d", ci, co, k, s, p);
    weight = register_parameter("weight", Tensor::zeros({ci, co, k, k}, dtype));
    if (has_bias) bias = register_parameter("bias", Tensor::zeros({co}, dtype));
    reset_parameters(rng);
}

void ConvTranspose2d::reset_parameters(Rng& rng) {
    kaiming_uniform_(weight, std::sqrt(5.0), rng);  // fan_in = C_out * k * k, as PyTorch computes it
    if (bias.defined()) {
        const double bound = 1.0 / std::sqrt(double(fan_in_and_fan_out(weight).first));
        uniform_(bias, -bound, bound, rng);
    }
}

Tensor ConvTranspose2d::forward(const Tensor& x) {
    LSF_CHECK(x.dim() == 4 && x.size(1) == in_channels,
              "ConvTranspose2d(%lld -> %lld): expected input (B, %lld, H, W), got %s", (long long)in_channels,
              (long long)out_channels, (long long)in_channels, x.str().c_str());
    return conv_transpose2d(x, weight, bias, stride, padding);
}

Tensor ZeroPad2d::forward(const Tensor& x) {
    LSF_CHECK(x.dim() == 4, "ZeroPad2d: expected input (B, C, H, W), got %s", x.str().c_str());
    if (padding == 0) return x;
    const int64_t B = x.size(0), C = x.size(1), H = x.size(2), W = x.size(3), p = padding;
    Tensor side = Tensor::zeros({B, C, H, p}, x.dtype());
    Tensor wide = concat({side, x, side}, 3);  // (B, C, H, W + 2p)
    Tensor cap = Tensor::zeros({B, C, p, W + 2 * p}, x.dtype());
    return concat({cap, wide, cap}, 2);  // (B, C, H + 2p, W + 2p)
}

}  // namespace lsf::nn
