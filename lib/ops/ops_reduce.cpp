// Sum and mean over axes, and sum_to (the adjoint of broadcasting).
// A reduction over several axes is done one contiguous run of axes at a time, each as
// (outer, red, inner) -> (outer, inner), summing in index order (thread-count independent).
#include <algorithm>

#include "lib/kernels/elementwise.h"
#include "lib/ops/dispatch.h"
#include "lib/ops/ops.h"

namespace lsf {
namespace {

std::vector<int64_t> normalise_axes(const std::vector<int64_t>& axes, int64_t rank, const char* op) {
    std::vector<int64_t> out;
    for (int64_t a : axes) {
        int64_t b = a < 0 ? a + rank : a;
        LSF_CHECK(b >= 0 && b < rank, "%s: axis %lld out of range for rank %lld", op, (long long)a, (long long)rank);
        out.push_back(b);
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
}

// Sum over sorted axes, keeping them as size-1 axes. No autograd.
Tensor sum_keepdim_raw(const Tensor& x, const std::vector<int64_t>& axes) {
    Tensor cur = x;
    Shape shape = x.shape();
    size_t i = 0;
    while (i < axes.size()) {
        size_t j = i;
        while (j + 1 < axes.size() && axes[j + 1] == axes[j] + 1) ++j;  // contiguous run [axes[i], axes[j]]
        int64_t outer = 1, red = 1, inner = 1;
        for (int64_t d = 0; d < int64_t(shape.size()); ++d) {
            if (d < axes[i]) outer *= shape[size_t(d)];
            else if (d <= axes[j]) red *= shape[size_t(d)];
            else inner *= shape[size_t(d)];
        }
        for (size_t k = i; k <= j; ++k) shape[size_t(axes[k])] = 1;
        Tensor out = Tensor::empty(shape, x.dtype());
        LSF_DISPATCH_FLOAT(x.dtype(), T,
                           { kernels::reduce_sum_mid(cur.data<T>(), out.data<T>(), outer, red, inner); });
        cur = out;
        i = j + 1;
    }
    return cur.impl_ptr() == x.impl_ptr() ? x.clone() : cur;
}

Shape drop_axes(const Shape& s, const std::vector<int64_t>& axes) {
    Shape out;
    for (int64_t d = 0; d < int64_t(s.size()); ++d)
        if (!std::binary_search(axes.begin(), axes.end(), d)) out.push_back(s[size_t(d)]);
    return out;
}

}  // namespace

Tensor sum(const Tensor& x, const std::vector<int64_t>& axes_in, bool keepdim) {
    std::vector<int64_t> axes = normalise_axes(axes_in, x.dim(), "sum");
    Tensor kept = sum_keepdim_raw(x, axes);
    Tensor out = keepdim ? kept : reshape(kept.detach(), drop_axes(x.shape(), axes)).detach();
    if (needs_grad(x)) {
        Shape kept_shape = kept.shape(), in_shape = x.shape();
        record(out, Op::sum, {x}, [kept_shape, in_shape](const Tensor& g) -> Grads {
            // Broadcast the gradient back over the summed axes.
            return {add(Tensor::zeros(in_shape, g.dtype()), reshape(g, kept_shape))};
        });
    }
    return out;
}

Tensor sum(const Tensor& x) {
    std::vector<int64_t> all(size_t(x.dim()));
    for (int64_t i = 0; i < x.dim(); ++i) all[size_t(i)] = i;
    return sum(x, all, false);
}

Tensor mean(const Tensor& x, const std::vector<int64_t>& axes_in, bool keepdim) {
    std::vector<int64_t> axes = normalise_axes(axes_in, x.dim(), "mean");
    int64_t count = 1;
    for (int64_t a : axes) count *= x.shape()[size_t(a)];
    LSF_CHECK(count > 0, "mean over an empty axis of %s", x.str().c_str());
    return mul_scalar(sum(x, axes, keepdim), 1.0 / double(count));
}

Tensor mean(const Tensor& x) {
    std::vector<int64_t> all(size_t(x.dim()));
    for (int64_t i = 0; i < x.dim(); ++i) all[size_t(i)] = i;
    return mean(x, all, false);
}

Tensor sum_to(const Tensor& x, const Shape& shape) {
    if (x.shape() == shape) return x;
    LSF_CHECK(shape.size() <= x.shape().size(), "sum_to: %s cannot reduce to %s", x.str().c_str(),
              shape_str(shape).c_str());
    size_t lead = x.shape().size() - shape.size();
    std::vector<int64_t> axes;
    for (size_t d = 0; d < x.shape().size(); ++d) {
        if (d < lead) axes.push_back(int64_t(d));
        else if (shape[d - lead] == 1 && x.shape()[d] != 1) axes.push_back(int64_t(d));
        else LSF_CHECK(shape[d - lead] == x.shape()[d], "sum_to: %s cannot reduce to %s", x.str().c_str(),
                       shape_str(shape).c_str());
    }
    return reshape(sum(x, axes, true), shape);
}

}  // namespace lsf
