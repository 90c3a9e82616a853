// Unary elementwise ops, forward and backward side by side. Each backward uses the saved input
// or output (whichever is cheaper), never recomputes through other recorded ops.
#include <cmath>

#include "lib/kernels/elementwise.h"
#include "lib/ops/dispatch.h"
#include "lib/ops/ops.h"

namespace lsf {
namespace {

// out = f(x) for a floating tensor.
template <class F> Tensor map_unary(const Tensor& x, F f_of_double_or_float) {
    Tensor out = Tensor::empty(x.shape(), x.dtype());
    LSF_DISPATCH_FLOAT(x.dtype(), T, {
        kernels::unary_map(x.data<T>(), out.data<T>(), x.numel(), [&](T v) { return T(f_of_double_or_float(v)); });
    });
    return out;
}

// grad_in = g * d(y, x) where d takes (x, y) of the forward pass.
template <class D> Tensor chain(const Tensor& g, const Tensor& x, const Tensor& y, D d) {
    Tensor out = Tensor::empty(g.shape(), g.dtype());
    LSF_DISPATCH_FLOAT(g.dtype(), T, {
        kernels::ternary_map(g.data<T>(), x.data<T>(), y.data<T>(), out.data<T>(), g.numel(),
                             [&](T gv, T xv, T yv) { return gv * T(d(xv, yv)); });
    });
    return out;
}

// Record a unary op whose derivative is d(x, y).
template <class D> void record_unary(Tensor& y, const Tensor& x, Op op, D d) {
    if (!needs_grad(x)) return;
    record(y, op, {x}, [xs = x.detach(), ys = y.detach(), d](const Tensor& g) -> Grads {
        return {chain(g, xs, ys, d)};
    });
}

}  // namespace

Tensor neg(const Tensor& x) {
    Tensor y = map_unary(x, [](auto v) { return -v; });
    if (needs_grad(x)) record(y, Op::neg, {x}, [](const Tensor& g) -> Grads { return {neg(g)}; });
    return y;
}

Tensor relu(const Tensor& x) {
    Tensor y = map_unary(x, [](auto v) { return v > 0 ? v : decltype(v)(0); });
    record_unary(y, x, Op::relu, [](auto xv, auto) { return xv > 0 ? 1.0 : 0.0; });
    return y;
}

Tensor sigmoid(const Tensor& x) {
    Tensor y = map_unary(x, [](auto v) {
        using T = decltype(v);
        return v >= 0 ? T(1) / (T(1) + std::exp(-v)) : std::exp(v) / (T(1) + std::exp(v));
    });
    record_unary(y, x, Op::sigmoid, [](auto, auto yv) { return yv * (1 - yv); });
    return y;
}

Tensor softplus(const Tensor& x) {
    // log(1 + e^x) = max(x, 0) + log1p(e^-|x|)
    Tensor y = map_unary(x, [](auto v) { return std::max(v, decltype(v)(0)) + std::log1p(std::exp(-std::abs(v))); });
    record_unary(y, x, Op::softplus, [](auto xv, auto) {
        return xv >= 0 ? 1.0 / (1.0 + std::exp(-double(xv))) : std::exp(double(xv)) / (1.0 + std::exp(double(xv)));
    });
    return y;
}

Tensor exp(const Tensor& x) {
    Tensor y = map_unary(x, [](auto v) { return std::exp(v); });
    record_unary(y, x, Op::exp, [](auto, auto yv) { return yv; });
    return y;
}

Tensor log(const Tensor& x) {
    Tensor y = map_unary(x, [](auto v) { return std::log(v); });
    record_unary(y, x, Op::log, [](auto xv, auto) { return 1.0 / double(xv); });
    return y;
}

Tensor sqrt(const Tensor& x) {
    Tensor y = map_unary(x, [](auto v) { return std::sqrt(v); });
    record_unary(y, x, Op::sqrt, [](auto, auto yv) { return 0.5 / double(yv); });
    return y;
}

Tensor abs(const Tensor& x) {
    Tensor y = map_unary(x, [](auto v) { return std::abs(v); });
    record_unary(y, x, Op::abs, [](auto xv, auto) { return xv > 0 ? 1.0 : (xv < 0 ? -1.0 : 0.0); });
    return y;
}

Tensor clamp(const Tensor& x, double lo, double hi) {
    LSF_CHECK(lo <= hi, "clamp: lo %g > hi %g", lo, hi);
    Tensor y = map_unary(x, [lo, hi](auto v) {
        using T = decltype(v);
        return std::min(std::max(v, T(lo)), T(hi));
    });
    record_unary(y, x, Op::clamp, [lo, hi](auto xv, auto) { return (xv >= lo && xv <= hi) ? 1.0 : 0.0; });
    return y;
}

// sin and cos (OpenPCDet's add_sin_difference, box corners from headings). The derivative is
// evaluated in the tensor's dtype, as std::sin / std::cos of the float or double element.
Tensor sin(const Tensor& x) {
    Tensor y = map_unary(x, [](auto v) { return std::sin(v); });
    record_unary(y, x, Op::sin, [](auto xv, auto) { return std::cos(xv); });
    return y;
}

Tensor cos(const Tensor& x) {
    Tensor y = map_unary(x, [](auto v) { return std::cos(v); });
    record_unary(y, x, Op::cos, [](auto xv, auto) { return -std::sin(xv); });
    return y;
}

}  // namespace lsf
