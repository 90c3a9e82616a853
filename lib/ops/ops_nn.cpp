// softmax, log_softmax (over any axis) and seeded dropout, forward and backward side by side.
// softmax/log_softmax save their output: the backward needs only y
// (see lib/kernels/norm_softmax_dropout.h).
// dropout draws its mask from a counter-based hash of (seed, element index), so a given seed gives
// the same mask for any thread count; the caller advances the seed per step (nn/ Dropout module).
#include "lib/kernels/norm_softmax_dropout.h"
#include "lib/ops/dispatch.h"
#include "lib/ops/ops.h"

namespace lsf {
namespace {

struct AxisView {
    int64_t outer = 1, n = 1, inner = 1;
};

AxisView axis_view(const Tensor& x, int64_t axis_in, const char* op) {
    const int64_t axis = axis_in < 0 ? axis_in + x.dim() : axis_in;
    LSF_CHECK(axis >= 0 && axis < x.dim(), "%s: axis %lld out of range for %s", op, (long long)axis_in,
              x.str().c_str());
    AxisView v;
    for (int64_t d = 0; d < x.dim(); ++d) {
        if (d < axis) v.outer *= x.size(d);
        else if (d == axis) v.n = x.size(d);
        else v.inner *= x.size(d);
    }
    return v;
}

Tensor softmax_any(const Tensor& x, int64_t axis, bool log_out) {
    const char* name = log_out ? "log_softmax" : "softmax";
    AxisView v = axis_view(x, axis, name);
    Tensor y = Tensor::empty(x.shape(), x.dtype());
    LSF_DISPATCH_FLOAT(x.dtype(), T, {
        if (v.n > 0) kernels::softmax_mid(x.data<T>(), y.data<T>(), v.outer, v.n, v.inner, log_out);
    });
    if (needs_grad(x))
        record(y, log_out ? Op::log_softmax : Op::softmax, {x}, [v, ys = y.detach(), log_out](const Tensor& g) -> Grads {
            Tensor dx = Tensor::empty(g.shape(), g.dtype());
            LSF_DISPATCH_FLOAT(g.dtype(), T, {
                if (v.n > 0)
                    kernels::softmax_mid_backward(g.data<T>(), ys.data<T>(), dx.data<T>(), v.outer, v.n, v.inner, log_out);
            });
            return {dx};
        });
    return y;
}

}  // namespace

Tensor softmax(const Tensor& x, int64_t axis) { return softmax_any(x, axis, false); }
Tensor log_softmax(const Tensor& x, int64_t axis) { return softmax_any(x, axis, true); }

Tensor dropout(const Tensor& x, double p, bool training, uint64_t seed) {
    LSF_CHECK(p >= 0 && p < 1, "dropout: p = %g must be in [0, 1)", p);
    if (!training || p == 0) return x;
    Tensor y = Tensor::empty(x.shape(), x.dtype());
    Tensor keep = Tensor::empty(x.shape(), DType::u8);
    LSF_DISPATCH_FLOAT(x.dtype(), T, {
        kernels::dropout_forward(x.data<T>(), y.data<T>(), keep.data<uint8_t>(), x.numel(), p, seed);
    });
    if (needs_grad(x))
        record(y, Op::dropout, {x}, [keep, p](const Tensor& g) -> Grads {
            Tensor dx = Tensor::empty(g.shape(), g.dtype());
            LSF_DISPATCH_FLOAT(g.dtype(), T, {
                kernels::dropout_backward(g.data<T>(), keep.data<uint8_t>(), dx.data<T>(), g.numel(), p);
            });
            return {dx};
        });
    return y;
}

}  // namespace lsf
