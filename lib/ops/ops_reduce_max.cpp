// max over one axis (+ argmax). The input is viewed as (outer, red, inner); backward sends the
// output gradient to the first position of the maximum (PyTorch's max(dim) convention), zero elsewhere.
// Used by OpenPCDet-style heads for class scores (max over classes) and by pooling composites.
#include "lib/kernels/reduce_max.h"
#include "lib/ops/dispatch.h"
#include "lib/ops/ops.h"

namespace lsf {
namespace {

struct MidView {
    int64_t axis = 0, outer = 1, red = 1, inner = 1;
};

MidView mid_view(const Tensor& x, int64_t axis_in, const char* op) {
    MidView v;
    v.axis = axis_in < 0 ? axis_in + x.dim() : axis_in;
    LSF_CHECK(v.axis >= 0 && v.axis < x.dim(), "%s: axis %lld out of range for %s", op, (long long)axis_in,
              x.str().c_str());
    for (int64_t d = 0; d < x.dim(); ++d) {
        if (d < v.axis) v.outer *= x.size(d);
        else if (d == v.axis) v.red = x.size(d);
        else v.inner *= x.size(d);
    }
    LSF_CHECK(v.red > 0, "%s: empty axis %lld of %s", op, (long long)v.axis, x.str().c_str());
    return v;
}

Shape reduced_shape(const Tensor& x, int64_t axis, bool keepdim) {
    Shape s = x.shape();
    if (keepdim) s[size_t(axis)] = 1;
    else s.erase(s.begin() + axis);
    return s;
}

// values (outer, inner) and first argmax (outer, inner) i64. No autograd.
void max_raw(const Tensor& x, const MidView& v, Tensor& values, Tensor& arg) {
    arg = Tensor::empty({v.outer, v.inner}, DType::i64);
    values = Tensor::empty({v.outer, v.inner}, x.dtype());
    LSF_DISPATCH_FLOAT(x.dtype(), T, {
        kernels::max_mid(x.data<T>(), values.data<T>(), arg.data<int64_t>(), v.outer, v.red, v.inner);
    });
}

}  // namespace

Tensor max(const Tensor& x, int64_t axis, bool keepdim) {
    MidView v = mid_view(x, axis, "max");
    Tensor values, arg;
    max_raw(x, v, values, arg);
    values.impl().shape = reduced_shape(x, v.axis, keepdim);
    if (needs_grad(x))
        record(values, Op::max, {x}, [v, arg, in_shape = x.shape()](const Tensor& g) -> Grads {
            Tensor dx = Tensor::empty(in_shape, g.dtype());
            LSF_DISPATCH_FLOAT(g.dtype(), T, {
                kernels::max_mid_backward(g.data<T>(), arg.data<int64_t>(), dx.data<T>(), v.outer, v.red, v.inner);
            });
            return {dx};
        });
    return values;
}

Tensor argmax(const Tensor& x, int64_t axis) {
    MidView v = mid_view(x, axis, "argmax");
    Tensor values, arg;
    max_raw(x, v, values, arg);
    arg.impl().shape = reduced_shape(x, v.axis, false);
    return arg;
}

}  // namespace lsf
