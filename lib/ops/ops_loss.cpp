// Loss primitives, elementwise (cross_entropy per row), forward and backward side by side:
//   smooth_l1            OpenPCDet WeightedSmoothL1Loss.smooth_l1_loss (NaN targets give 0 loss)
//   sigmoid_focal_loss   OpenPCDet SigmoidFocalClassificationLoss (pcdet/utils/loss_utils.py):
//                        alpha_t * pt^gamma * BCE-with-logits, gradient through pt as in PyTorch;
//                        pt^gamma by multiplication for a small integer gamma (OpenPCDet's 2.0), the
//                        targets' gradient only when they required grad (never in training)
//   binary_cross_entropy_with_logits, cross_entropy (logits (N, K), i64 target, target < 0 ignored)
// Code weights, anchor weights and reductions are composites in nn/functional (mul, sum).
#include <cmath>

#include "lib/kernels/elementwise.h"
#include "lib/kernels/norm_softmax_dropout.h"
#include "lib/ops/dispatch.h"
#include "lib/ops/ops.h"

namespace lsf {
namespace {

double bce_logits(double x, double t) { return std::max(x, 0.0) - x * t + std::log1p(std::exp(-std::abs(x))); }
double sigmoid_d(double x) { return x >= 0 ? 1 / (1 + std::exp(-x)) : std::exp(x) / (1 + std::exp(x)); }

// out = f(a, b) elementwise (same shapes), f evaluated in double.
template <class F> Tensor map2(const Tensor& a, const Tensor& b, F f) {
    Tensor out = Tensor::empty(a.shape(), a.dtype());
    LSF_DISPATCH_FLOAT(a.dtype(), T, {
        kernels::binary_map(a.data<T>(), b.data<T>(), out.data<T>(), a.numel(),
                            [&](T x, T y) { return T(f(double(x), double(y))); });
    });
    return out;
}

// out = g * d(a, b) elementwise, d evaluated in double.
template <class D> Tensor chain2(const Tensor& g, const Tensor& a, const Tensor& b, D d) {
    Tensor out = Tensor::empty(a.shape(), a.dtype());
    LSF_DISPATCH_FLOAT(a.dtype(), T, {
        kernels::ternary_map(g.data<T>(), a.data<T>(), b.data<T>(), out.data<T>(), a.numel(),
                             [&](T gv, T x, T y) { return T(double(gv) * d(double(x), double(y))); });
    });
    return out;
}

void check_loss_pair(const Tensor& a, const Tensor& b, const char* op) {
    check_float_pair(a, b, op);
    check_same_shape(a, b, op);
}

// Focal-loss pieces of OpenPCDet at one element: p = sigmoid(x), alpha_t, pt = t (1 - p) + (1 - t) p
// and the BCE with logits; e = exp(-|x|) is shared by p and the BCE.
struct Focal {
    double p, aw, pt, bce;
    Focal(double x, double t, double alpha) {
        const double e = std::exp(-std::abs(x));
        p = x >= 0 ? 1 / (1 + e) : e / (1 + e);
        aw = t * alpha + (1 - t) * (1 - alpha);
        pt = t * (1 - p) + (1 - t) * p;
        bce = std::max(x, 0.0) - x * t + std::log1p(e);
    }
};

// pt^gamma and pt^(gamma - 1): repeated multiplication when gamma is an integer in [0, 8], else
// std::pow. pt^(gamma - 1) only appears times gamma: 0 at gamma = 0, and taken as 0 at pt = 0
// for a fractional gamma (where gamma < 1 would give inf).
class FocalPow {
public:
    explicit FocalPow(double gamma)
        : gamma_(gamma), n_(gamma == std::floor(gamma) && gamma <= 8 ? int(gamma) : -1) {}
    double pow(double pt) const { return n_ >= 0 ? ipow(pt, n_) : std::pow(pt, gamma_); }
    double pow_m1(double pt) const {
        if (n_ >= 1) return ipow(pt, n_ - 1);
        if (n_ == 0 || pt <= 0) return 0;
        return std::pow(pt, gamma_ - 1);
    }

private:
    static double ipow(double v, int n) {
        double r = 1;
        for (int i = 0; i < n; ++i) r *= v;
        return r;
    }
    double gamma_;
    int n_;  // gamma as a small integer, -1 when fractional or large
};

}  // namespace

Tensor smooth_l1(const Tensor& pred, const Tensor& target, double beta) {
    check_loss_pair(pred, target, "smooth_l1");
    LSF_CHECK(beta >= 0, "smooth_l1: beta %g < 0", beta);
    auto f = [beta](double x, double t) {
        if (std::isnan(t)) return 0.0;
        double n = std::abs(x - t);
        return beta < 1e-5 ? n : (n < beta ? 0.5 * n * n / beta : n - 0.5 * beta);
    };
    Tensor out = map2(pred, target, f);
    if (needs_grad(pred, target))
        record(out, Op::smooth_l1, {pred, target}, [p = pred.detach(), t = target.detach(), beta](const Tensor& g) -> Grads {
            auto d = [beta](double x, double y) {
                if (std::isnan(y)) return 0.0;
                double e = x - y, s = e > 0 ? 1.0 : (e < 0 ? -1.0 : 0.0);
                return (beta < 1e-5 || std::abs(e) >= beta) ? s : e / beta;
            };
            Tensor gp = chain2(g, p, t, d);
            return {gp, neg(gp)};
        });
    return out;
}

Tensor sigmoid_focal_loss(const Tensor& logits, const Tensor& targets, double alpha, double gamma) {
    check_loss_pair(logits, targets, "sigmoid_focal_loss");
    LSF_CHECK(gamma >= 0, "sigmoid_focal_loss: gamma %g < 0", gamma);
    const FocalPow pw(gamma);
    Tensor out = map2(logits, targets, [alpha, pw](double x, double t) {
        Focal f(x, t, alpha);
        return f.aw * pw.pow(f.pt) * f.bce;
    });
    if (needs_grad(logits, targets))
        record(out, Op::sigmoid_focal_loss, {logits, targets},
               [x = logits.detach(), t = targets.detach(), gx = logits.requires_grad(),
                gt = targets.requires_grad(), alpha, gamma, pw](const Tensor& g) -> Grads {
                   Tensor dx, dt;  // undefined = no gradient
                   if (gx)
                       dx = chain2(g, x, t, [alpha, gamma, pw](double xv, double tv) {
                           Focal f(xv, tv, alpha);
                           double dpt = (1 - 2 * tv) * f.p * (1 - f.p);
                           return f.aw * (gamma * pw.pow_m1(f.pt) * dpt * f.bce + pw.pow(f.pt) * (f.p - tv));
                       });
                   if (gt)
                       dt = chain2(g, x, t, [alpha, gamma, pw](double xv, double tv) {
                           Focal f(xv, tv, alpha);
                           const double ptg = pw.pow(f.pt);
                           return (2 * alpha - 1) * ptg * f.bce +
                                  f.aw * gamma * pw.pow_m1(f.pt) * (1 - 2 * f.p) * f.bce - f.aw * ptg * xv;
                       });
                   return {dx, dt};
               });
    return out;
}

Tensor binary_cross_entropy_with_logits(const Tensor& logits, const Tensor& targets) {
    check_loss_pair(logits, targets, "binary_cross_entropy_with_logits");
    Tensor out = map2(logits, targets, bce_logits);
    if (needs_grad(logits, targets))
        record(out, Op::binary_cross_entropy_with_logits, {logits, targets},
               [x = logits.detach(), t = targets.detach()](const Tensor& g) -> Grads {
                   return {chain2(g, x, t, [](double xv, double tv) { return sigmoid_d(xv) - tv; }),
                           chain2(g, x, t, [](double xv, double) { return -xv; })};
               });
    return out;
}

Tensor cross_entropy(const Tensor& logits, const Tensor& target) {
    LSF_CHECK(logits.dim() == 2 && logits.size(1) > 0, "cross_entropy: logits must be (N, K), got %s",
              logits.str().c_str());
    LSF_CHECK((target.dtype() == DType::i64 || target.dtype() == DType::i32) && target.dim() == 1 &&
                  target.size(0) == logits.size(0),
              "cross_entropy: target must be i64 (N) for logits %s, got %s", logits.str().c_str(), target.str().c_str());
    const int64_t N = logits.size(0), K = logits.size(1);
    Tensor t = target.dtype() == DType::i64 ? target : target.to(DType::i64);
    for (int64_t r = 0; r < N; ++r)
        LSF_CHECK(t.data<int64_t>()[r] < K, "cross_entropy: target[%lld] = %lld >= %lld classes", (long long)r,
                  (long long)t.data<int64_t>()[r], (long long)K);
    Tensor loss = Tensor::empty({N}, logits.dtype()), prob = Tensor::empty({N, K}, logits.dtype());
    LSF_DISPATCH_FLOAT(logits.dtype(), T, {
        kernels::cross_entropy_rows(logits.data<T>(), t.data<int64_t>(), loss.data<T>(), prob.data<T>(), N, K);
    });
    if (needs_grad(logits))
        record(loss, Op::cross_entropy, {logits}, [prob, t, N, K](const Tensor& g) -> Grads {
            Tensor dx = Tensor::empty({N, K}, g.dtype());
            LSF_DISPATCH_FLOAT(g.dtype(), T, {
                kernels::cross_entropy_backward(g.data<T>(), prob.data<T>(), t.data<int64_t>(), dx.data<T>(), N, K);
            });
            return {dx};
        });
    return loss;
}

}  // namespace lsf
