// Elementwise binary ops with broadcasting: add, sub, mul, div (+ scalar forms, in-place add).
// Backward: the gradient of each input is the output gradient times the local derivative, summed
// back over the axes that were broadcast (sum_to).
#include "lib/kernels/elementwise.h"
#include "lib/ops/dispatch.h"
#include "lib/ops/ops.h"

namespace lsf {
namespace {

enum class BinOp { add, sub, mul, div };

Tensor binary_forward(BinOp op, const Tensor& a, const Tensor& b) {
    check_float_pair(a, b, "binary op");
    kernels::BroadcastPlan plan = kernels::broadcast_plan(a.shape(), b.shape());
    Tensor out = Tensor::empty(plan.out_shape, a.dtype());
    LSF_DISPATCH_FLOAT(a.dtype(), T, {
        const T* pa = a.data<T>();
        const T* pb = b.data<T>();
        T* po = out.data<T>();
        switch (op) {
            case BinOp::add: kernels::binary_broadcast(pa, pb, po, plan, [](T x, T y) { return x + y; }); break;
            case BinOp::sub: kernels::binary_broadcast(pa, pb, po, plan, [](T x, T y) { return x - y; }); break;
            case BinOp::mul: kernels::binary_broadcast(pa, pb, po, plan, [](T x, T y) { return x * y; }); break;
            case BinOp::div: kernels::binary_broadcast(pa, pb, po, plan, [](T x, T y) { return x / y; }); break;
        }
    });
    return out;
}

}  // namespace

Tensor add(const Tensor& a, const Tensor& b) {
    Tensor out = binary_forward(BinOp::add, a, b);
    if (needs_grad(a, b))
        record(out, Op::add, {a, b}, [sa = a.shape(), sb = b.shape()](const Tensor& g) -> Grads {
            return {sum_to(g, sa), sum_to(g, sb)};
        });
    return out;
}

Tensor sub(const Tensor& a, const Tensor& b) {
    Tensor out = binary_forward(BinOp::sub, a, b);
    if (needs_grad(a, b))
        record(out, Op::sub, {a, b}, [sa = a.shape(), sb = b.shape()](const Tensor& g) -> Grads {
            return {sum_to(g, sa), sum_to(neg(g), sb)};
        });
    return out;
}

Tensor mul(const Tensor& a, const Tensor& b) {
    Tensor out = binary_forward(BinOp::mul, a, b);
    if (needs_grad(a, b))
        record(out, Op::mul, {a, b}, [a = a.detach(), b = b.detach()](const Tensor& g) -> Grads {
            return {sum_to(mul(g, b), a.shape()), sum_to(mul(g, a), b.shape())};
        });
    return out;
}

Tensor div(const Tensor& a, const Tensor& b) {
    Tensor out = binary_forward(BinOp::div, a, b);
    if (needs_grad(a, b))
        record(out, Op::div, {a, b}, [a = a.detach(), b = b.detach()](const Tensor& g) -> Grads {
            Tensor ga = div(g, b);                  // d(a/b)/da = 1/b
            Tensor gb = neg(div(mul(ga, a), b));    // d(a/b)/db = -a/b^2
            return {sum_to(ga, a.shape()), sum_to(gb, b.shape())};
        });
    return out;
}

Tensor add_scalar(const Tensor& a, double s) {
    Tensor out = Tensor::empty(a.shape(), a.dtype());
    LSF_DISPATCH_FLOAT(a.dtype(), T, {
        kernels::unary_map(a.data<T>(), out.data<T>(), a.numel(), [s](T x) { return x + T(s); });
    });
    if (needs_grad(a)) record(out, Op::add_scalar, {a}, [](const Tensor& g) -> Grads { return {g}; });
    return out;
}

Tensor mul_scalar(const Tensor& a, double s) {
    Tensor out = Tensor::empty(a.shape(), a.dtype());
    LSF_DISPATCH_FLOAT(a.dtype(), T, {
        kernels::unary_map(a.data<T>(), out.data<T>(), a.numel(), [s](T x) { return x * T(s); });
    });
    if (needs_grad(a))
        record(out, Op::mul_scalar, {a}, [s](const Tensor& g) -> Grads { return {mul_scalar(g, s)}; });
    return out;
}

void add_(Tensor& a, const Tensor& b) {
    check_float_pair(a, b, "add_");
    kernels::BroadcastPlan plan = kernels::broadcast_plan(a.shape(), b.shape());
    LSF_CHECK(plan.out_shape == a.shape(), "add_: %s does not broadcast to %s", b.str().c_str(), a.str().c_str());
    LSF_DISPATCH_FLOAT(a.dtype(), T, {
        T* pa = a.data<T>();
        kernels::binary_broadcast(pa, b.data<T>(), pa, plan, [](T x, T y) { return x + y; });
    });
}

void mul_scalar_(Tensor& a, double s) {
    LSF_DISPATCH_FLOAT(a.dtype(), T, {
        T* p = a.data<T>();
        kernels::unary_map(p, p, a.numel(), [s](T x) { return x * T(s); });
    });
}

}  // namespace lsf
