// Batch normalisation over (N, C), (N, C, L) [BatchNorm1d] and (B, C, H, W) [BatchNorm2d], seen as
// (outer, C, inner). Training: batch mean and biased variance normalise; the running estimates move
// by `momentum` (PyTorch convention, unbiased variance), OpenPCDet uses eps 1e-3, momentum 0.01.
// Eval: running statistics. Backward (both modes) is side by side; statistics are kept in double.
// batch_norm_relu fuses the ReLU that follows every BN in OpenPCDet's BEV backbone (one pass less).
#include <cmath>
#include <memory>

#include "lib/kernels/elementwise.h"
#include "lib/kernels/norm_softmax_dropout.h"
#include "lib/ops/dispatch.h"
#include "lib/ops/ops.h"

namespace lsf {
namespace {

struct BnStats {
    int64_t outer = 1, C = 1, inner = 1;
    std::vector<double> mean, invstd, gamma;
    bool batch_stats = false;
};

std::vector<double> to_double(const Tensor& t) {
    Tensor d = t.to(DType::f64);
    return d.to_vector<double>();
}

void write_from_double(Tensor& t, const std::vector<double>& v) {
    LSF_DISPATCH_FLOAT(t.dtype(), T, {
        T* p = t.data<T>();
        for (size_t i = 0; i < v.size(); ++i) p[i] = T(v[i]);
    });
}

Tensor batch_norm_any(const Tensor& x, const Tensor& gamma, const Tensor& beta, Tensor& running_mean,
                      Tensor& running_var, bool training, double momentum, double eps, bool relu) {
    LSF_CHECK(x.dim() >= 2 && x.dim() <= 4, "batch_norm: expected (N, C), (N, C, L) or (B, C, H, W), got %s",
              x.str().c_str());
    auto st = std::make_shared<BnStats>();
    st->C = x.size(1);
    st->outer = x.size(0);
    for (int64_t d = 2; d < x.dim(); ++d) st->inner *= x.size(d);
    for (const Tensor* t : std::initializer_list<const Tensor*>{&gamma, &beta, &running_mean, &running_var}) {
        check_shape(*t, {st->C}, "batch_norm parameter");
        check_float_pair(x, *t, "batch_norm");
    }
    const int64_t M = st->outer * st->inner;
    std::vector<double> mean(size_t(st->C)), var(size_t(st->C));
    if (training) {
        LSF_CHECK(M > 1, "batch_norm: training needs more than one value per channel, got %s", x.str().c_str());
        LSF_DISPATCH_FLOAT(x.dtype(), T, { kernels::bn_stats(x.data<T>(), st->outer, st->C, st->inner, mean.data(), var.data()); });
        LSF_DISPATCH_FLOAT(x.dtype(), T, {
            kernels::bn_update_running(running_mean.data<T>(), running_var.data<T>(), mean.data(), var.data(), st->C, M,
                                       momentum);
        });
    } else {
        mean = to_double(running_mean);
        var = to_double(running_var);
    }
    st->gamma = to_double(gamma);
    std::vector<double> b = to_double(beta), scale(mean.size()), shift(mean.size());
    st->invstd.resize(mean.size());
    for (size_t c = 0; c < mean.size(); ++c) {
        st->invstd[c] = 1.0 / std::sqrt(var[c] + eps);
        scale[c] = st->gamma[c] * st->invstd[c];
        shift[c] = b[c] - mean[c] * scale[c];
    }
    st->mean = std::move(mean);
    st->batch_stats = training;
    Tensor y = Tensor::empty(x.shape(), x.dtype());
    LSF_DISPATCH_FLOAT(x.dtype(), T, {
        kernels::bn_apply(x.data<T>(), y.data<T>(), st->outer, st->C, st->inner, scale.data(), shift.data(), relu);
    });
    if (needs_grad(x, gamma, beta))
        record(y, relu ? Op::batch_norm_relu : Op::batch_norm, {x, gamma, beta},
               [st, xs = x.detach(), ys = y.detach(), relu](const Tensor& g_in) -> Grads {
                   Tensor g = g_in;
                   if (relu) {  // through the ReLU first: pass g where the output is positive
                       g = Tensor::empty(g_in.shape(), g_in.dtype());
                       LSF_DISPATCH_FLOAT(g_in.dtype(), T, {
                           kernels::ternary_map(g_in.data<T>(), ys.data<T>(), ys.data<T>(), g.data<T>(), g.numel(),
                                                [](T gv, T yv, T) { return yv > 0 ? gv : T(0); });
                       });
                   }
                   const size_t C = size_t(st->C);
                   std::vector<double> sum_g(C), sum_gx(C);
                   Tensor dx = Tensor::empty(xs.shape(), xs.dtype());
                   Tensor dgamma = Tensor::empty({st->C}, xs.dtype()), dbeta = Tensor::empty({st->C}, xs.dtype());
                   LSF_DISPATCH_FLOAT(xs.dtype(), T, {
                       kernels::bn_grad_sums(g.data<T>(), xs.data<T>(), st->outer, st->C, st->inner, st->mean.data(),
                                             st->invstd.data(), sum_g.data(), sum_gx.data());
                       kernels::bn_backward_input(g.data<T>(), xs.data<T>(), dx.data<T>(), st->outer, st->C, st->inner,
                                                  st->mean.data(), st->invstd.data(), st->gamma.data(), sum_g.data(),
                                                  sum_gx.data(), st->batch_stats);
                   });
                   write_from_double(dgamma, sum_gx);
                   write_from_double(dbeta, sum_g);
                   return {dx, dgamma, dbeta};
               });
    return y;
}

}  // namespace

Tensor batch_norm(const Tensor& x, const Tensor& gamma, const Tensor& beta, Tensor& running_mean, Tensor& running_var,
                  bool training, double momentum, double eps) {
    return batch_norm_any(x, gamma, beta, running_mean, running_var, training, momentum, eps, false);
}

Tensor batch_norm_relu(const Tensor& x, const Tensor& gamma, const Tensor& beta, Tensor& running_mean,
                       Tensor& running_var, bool training, double momentum, double eps) {
    return batch_norm_any(x, gamma, beta, running_mean, running_var, training, momentum, eps, true);
}

}  // namespace lsf
