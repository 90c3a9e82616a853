// sin_op: see angle_ops.h.
#include "detectors/model_utils/angle_ops.h"

#include <cmath>

#include "lib/autograd/autograd.h"

namespace lsf::det {
namespace {

template <class T> Tensor map_sin_cos(const Tensor& x, const Tensor* g) {  // g ? g * cos(x) : sin(x)
    Tensor out = Tensor::empty(x.shape(), x.dtype());
    const T* xp = x.data<T>();
    const T* gp = g ? g->data<T>() : nullptr;
    T* o = out.data<T>();
    for (int64_t i = 0; i < x.numel(); ++i) o[i] = gp ? gp[i] * std::cos(xp[i]) : std::sin(xp[i]);
    return out;
}
Tensor dispatch(const Tensor& x, const Tensor* g) {
    if (x.dtype() == DType::f64) return map_sin_cos<double>(x, g);
    LSF_CHECK(x.dtype() == DType::f32, "sin_op: expected f32 or f64, got %s", x.str().c_str());
    return map_sin_cos<float>(x, g);
}

}  // namespace

Tensor sin_op(const Tensor& x) {
    Tensor y = dispatch(x, nullptr);
    if (needs_grad(x))
        record(y, "sin", {x}, [xs = x.detach()](const Tensor& g) -> Grads { return {dispatch(xs, &g)}; });
    return y;
}

}  // namespace lsf::det
