// BatchNorm1d / BatchNorm2d (torch.nn spellings, OpenPCDet's eps 1e-3 / momentum 0.01 defaults).
// The statistics and their gradient are the batch_norm primitive (lib/ops); this file owns the
// parameters, the buffers (state_dict names as PyTorch) and track_batch, the one routine for a
// training batch's side effects (the fused paths of nn/fused/ call it with their own statistics).
#include "lib/kernels/norm_softmax_dropout.h"
#include "lib/ops/ops.h"
#include "nn/layers.h"

namespace lsf::nn {

BatchNorm::BatchNorm(const char* type, int64_t c, double eps_, double momentum_, DType dtype)
    : Layer(type), num_features(c), eps(eps_), momentum(momentum_) {
    LSF_CHECK(c > 0, "%s(%lld): num_features must be positive", type, (long long)c);
    LSF_CHECK(eps_ > 0 && momentum_ >= 0 && momentum_ <= 1, "%s: invalid eps %g / momentum %g", type, eps_, momentum_);
    weight = register_parameter("weight", Tensor::ones({c}, dtype));
    bias = register_parameter("bias", Tensor::zeros({c}, dtype));
    running_mean = register_buffer("running_mean", Tensor::zeros({c}, dtype));
    running_var = register_buffer("running_var", Tensor::ones({c}, dtype));
    num_batches_tracked = register_buffer("num_batches_tracked", Tensor::zeros({}, DType::i64));
}

void BatchNorm::reset_parameters() {
    weight.fill(1.0);
    bias.fill(0.0);
    running_mean.fill(0.0);
    running_var.fill(1.0);
    num_batches_tracked.fill(0.0);
}

Tensor BatchNorm::forward(const Tensor& x) {
    check_input(x);
    Tensor y = batch_norm(x, weight, bias, running_mean, running_var, is_training(), momentum, eps);
    track_batch();
    return y;
}

Tensor BatchNorm::forward_relu(const Tensor& x) {
    check_input(x);
    Tensor y = batch_norm_relu(x, weight, bias, running_mean, running_var, is_training(), momentum, eps);
    track_batch();
    return y;
}

void BatchNorm::track_batch() {
    if (is_training()) num_batches_tracked.data<int64_t>()[0] += 1;
}

void BatchNorm::track_batch(const std::vector<double>& mean, const std::vector<double>& var, int64_t count) {
    if (!is_training()) return;
    LSF_CHECK(int64_t(mean.size()) == num_features && int64_t(var.size()) == num_features && count > 1,
              "%s(%lld): batch statistics of %zu / %zu channels over %lld values", type_name().c_str(),
              (long long)num_features, mean.size(), var.size(), (long long)count);
    LSF_CHECK(running_mean.dtype() == DType::f32 || running_mean.dtype() == DType::f64,
              "%s: running statistics must be f32 or f64", type_name().c_str());
    if (running_mean.dtype() == DType::f32)
        kernels::bn_update_running(running_mean.data<float>(), running_var.data<float>(), mean.data(), var.data(),
                                   num_features, count, momentum);
    else
        kernels::bn_update_running(running_mean.data<double>(), running_var.data<double>(), mean.data(), var.data(),
                                   num_features, count, momentum);
    track_batch();
}

void BatchNorm1d::check_input(const Tensor& x) const {
    LSF_CHECK((x.dim() == 2 || x.dim() == 3) && x.size(1) == num_features,
              "BatchNorm1d(%lld): expected input (N, %lld) or (N, %lld, L), got %s", (long long)num_features,
              (long long)num_features, (long long)num_features, x.str().c_str());
}

void BatchNorm2d::check_input(const Tensor& x) const {
    LSF_CHECK(x.dim() == 4 && x.size(1) == num_features, "BatchNorm2d(%lld): expected input (B, %lld, H, W), got %s",
              (long long)num_features, (long long)num_features, x.str().c_str());
}

}  // namespace lsf::nn
