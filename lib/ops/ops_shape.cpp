// Shape and indexing ops: concat, slice, index_select, scatter_add, gather, forward and backward
// side by side. Each tensor is seen as (outer, n, inner) around the axis. The adjoint pairs are
// index_select <-> scatter_add and slice <-> zero-padded placement; concat backward slices.
// concat, slice and index_select move bytes and work for every dtype (gradients for f32/f64).
#include "lib/kernels/shape.h"
#include "lib/ops/dispatch.h"
#include "lib/ops/ops.h"

namespace lsf {
namespace {

int64_t norm_axis(int64_t axis, int64_t rank, const char* op) {
    int64_t a = axis < 0 ? axis + rank : axis;
    LSF_CHECK(a >= 0 && a < rank, "%s: axis %lld out of range for rank %lld", op, (long long)axis, (long long)rank);
    return a;
}

// Product of sizes before / after `axis`.
int64_t outer_of(const Shape& s, int64_t axis) {
    int64_t n = 1;
    for (int64_t d = 0; d < axis; ++d) n *= s[size_t(d)];
    return n;
}
int64_t inner_of(const Shape& s, int64_t axis) {
    int64_t n = 1;
    for (size_t d = size_t(axis) + 1; d < s.size(); ++d) n *= s[d];
    return n;
}

// An i64 copy of an i64/i32 index tensor, every entry checked to lie in [0, bound).
Tensor checked_index(const Tensor& index, int64_t bound, const char* op) {
    LSF_CHECK(index.dtype() == DType::i64 || index.dtype() == DType::i32, "%s: index must be i64 or i32, got %s",
              op, index.str().c_str());
    Tensor idx = index.dtype() == DType::i64 ? index : index.to(DType::i64);
    const int64_t* p = idx.data<int64_t>();
    for (int64_t k = 0; k < idx.numel(); ++k)
        LSF_CHECK(p[k] >= 0 && p[k] < bound, "%s: index[%lld] = %lld out of range [0, %lld)", op, (long long)k,
                  (long long)p[k], (long long)bound);
    return idx;
}

// out = x[..., start:end, ...] along axis (bytes, any dtype). No autograd.
Tensor slice_raw(const Tensor& x, int64_t axis, int64_t start, int64_t end) {
    Shape s = x.shape();
    const int64_t n = s[size_t(axis)], es = int64_t(dtype_size(x.dtype()));
    s[size_t(axis)] = end - start;
    Tensor out = Tensor::empty(s, x.dtype());
    const int64_t inner = inner_of(s, axis) * es;
    kernels::copy_rows(static_cast<const uint8_t*>(x.raw()), n * inner, start * inner, static_cast<uint8_t*>(out.raw()),
                       (end - start) * inner, 0, outer_of(s, axis), (end - start) * inner);
    return out;
}

// The adjoint of slice: zeros of `shape` with g placed at [start, start + g.size(axis)).
Tensor slice_backward(const Tensor& g, const Shape& shape, int64_t axis, int64_t start) {
    Tensor out = Tensor::zeros(shape, g.dtype());
    const int64_t es = int64_t(dtype_size(g.dtype())), inner = inner_of(shape, axis) * es;
    const int64_t len = g.size(axis) * inner;
    kernels::copy_rows(static_cast<const uint8_t*>(g.raw()), len, 0, static_cast<uint8_t*>(out.raw()),
                       shape[size_t(axis)] * inner, start * inner, outer_of(shape, axis), len);
    return out;
}

// out (outer, dim_size, inner) = scatter_add of src (outer, K, inner) by index (K). No autograd.
Tensor scatter_add_raw(const Tensor& src, int64_t axis, const Tensor& idx, int64_t dim_size) {
    Shape s = src.shape();
    const int64_t K = s[size_t(axis)];
    s[size_t(axis)] = dim_size;
    Tensor out = Tensor::empty(s, src.dtype());
    Tensor start = Tensor::empty({dim_size + 1}, DType::i64), items = Tensor::empty({K}, DType::i64);
    kernels::build_buckets(idx.data<int64_t>(), K, dim_size, start.data<int64_t>(), items.data<int64_t>());
    LSF_DISPATCH_FLOAT(src.dtype(), T, {
        kernels::scatter_add_buckets(src.data<T>(), start.data<int64_t>(), items.data<int64_t>(), out.data<T>(),
                                     outer_of(s, axis), K, dim_size, inner_of(s, axis));
    });
    return out;
}

// out (outer, K, inner) = x[:, idx, :] (bytes, any dtype). No autograd.
Tensor index_select_raw(const Tensor& x, int64_t axis, const Tensor& idx) {
    Shape s = x.shape();
    const int64_t n = s[size_t(axis)], K = idx.numel(), es = int64_t(dtype_size(x.dtype()));
    s[size_t(axis)] = K;
    Tensor out = Tensor::empty(s, x.dtype());
    kernels::index_select_mid(static_cast<const uint8_t*>(x.raw()), idx.data<int64_t>(),
                              static_cast<uint8_t*>(out.raw()), outer_of(s, axis), n, K, inner_of(s, axis) * es);
    return out;
}

}  // namespace

Tensor concat(const std::vector<Tensor>& xs, int64_t axis_in) {
    LSF_CHECK(!xs.empty(), "concat: no tensors");
    const int64_t axis = norm_axis(axis_in, xs[0].dim(), "concat");
    Shape s = xs[0].shape();
    int64_t total = 0;
    for (const Tensor& t : xs) {
        LSF_CHECK(t.dtype() == xs[0].dtype() && t.dim() == xs[0].dim(), "concat: %s vs %s", t.str().c_str(),
                  xs[0].str().c_str());
        for (int64_t d = 0; d < t.dim(); ++d)
            LSF_CHECK(d == axis || t.size(d) == s[size_t(d)], "concat: %s does not match %s outside axis %lld",
                      t.str().c_str(), xs[0].str().c_str(), (long long)axis);
        total += t.size(axis);
    }
    s[size_t(axis)] = total;
    Tensor out = Tensor::empty(s, xs[0].dtype());
    const int64_t es = int64_t(dtype_size(out.dtype())), inner = inner_of(s, axis) * es, outer = outer_of(s, axis);
    std::vector<int64_t> starts;
    int64_t at = 0;
    for (const Tensor& t : xs) {
        const int64_t len = t.size(axis) * inner;
        kernels::copy_rows(static_cast<const uint8_t*>(t.raw()), len, 0, static_cast<uint8_t*>(out.raw()),
                           total * inner, at * inner, outer, len);
        starts.push_back(at);
        at += t.size(axis);
    }
    bool any = false;
    for (const Tensor& t : xs) any = any || needs_grad(t);
    if (any) {
        std::vector<int64_t> sizes;
        for (const Tensor& t : xs) sizes.push_back(t.size(axis));
        record(out, Op::concat, xs, [axis, starts, sizes](const Tensor& g) -> Grads {
            Grads gs;
            for (size_t i = 0; i < sizes.size(); ++i) gs.push_back(slice_raw(g, axis, starts[i], starts[i] + sizes[i]));
            return gs;
        });
    }
    return out;
}

Tensor slice(const Tensor& x, int64_t axis_in, int64_t start, int64_t end) {
    const int64_t axis = norm_axis(axis_in, x.dim(), "slice");
    const int64_t n = x.size(axis);
    if (start < 0) start += n;
    if (end < 0) end += n;
    LSF_CHECK(0 <= start && start <= end && end <= n, "slice: [%lld, %lld) out of range for axis %lld of %s",
              (long long)start, (long long)end, (long long)axis, x.str().c_str());
    Tensor out = slice_raw(x, axis, start, end);
    if (needs_grad(x))
        record(out, Op::slice, {x}, [axis, start, shape = x.shape()](const Tensor& g) -> Grads {
            return {slice_backward(g, shape, axis, start)};
        });
    return out;
}

Tensor index_select(const Tensor& x, int64_t axis_in, const Tensor& index) {
    const int64_t axis = norm_axis(axis_in, x.dim(), "index_select");
    LSF_CHECK(index.dim() == 1, "index_select: index must be 1-D, got %s", index.str().c_str());
    Tensor idx = checked_index(index, x.size(axis), "index_select");
    Tensor out = index_select_raw(x, axis, idx);
    if (needs_grad(x))
        record(out, Op::index_select, {x}, [axis, idx, n = x.size(axis)](const Tensor& g) -> Grads {
            return {scatter_add_raw(g, axis, idx, n)};
        });
    return out;
}

Tensor scatter_add(const Tensor& src, int64_t axis_in, const Tensor& index, int64_t dim_size) {
    const int64_t axis = norm_axis(axis_in, src.dim(), "scatter_add");
    LSF_CHECK(index.dim() == 1 && index.numel() == src.size(axis),
              "scatter_add: index must be 1-D with %lld entries (src %s), got %s", (long long)src.size(axis),
              src.str().c_str(), index.str().c_str());
    LSF_CHECK(dim_size >= 0, "scatter_add: negative dim_size %lld", (long long)dim_size);
    Tensor idx = checked_index(index, dim_size, "scatter_add");
    Tensor out = scatter_add_raw(src, axis, idx, dim_size);
    if (needs_grad(src))
        record(out, Op::scatter_add, {src}, [axis, idx](const Tensor& g) -> Grads {
            return {index_select_raw(g, axis, idx)};
        });
    return out;
}

Tensor gather(const Tensor& x, int64_t axis_in, const Tensor& index) {
    const int64_t axis = norm_axis(axis_in, x.dim(), "gather");
    LSF_CHECK(index.dim() == x.dim(), "gather: index %s must have the rank of %s", index.str().c_str(),
              x.str().c_str());
    for (int64_t d = 0; d < x.dim(); ++d)
        LSF_CHECK(d == axis || index.size(d) == x.size(d), "gather: index %s and x %s differ outside axis %lld",
                  index.str().c_str(), x.str().c_str(), (long long)axis);
    Tensor idx = checked_index(index, x.size(axis), "gather");
    const int64_t outer = outer_of(x.shape(), axis), inner = inner_of(x.shape(), axis);
    const int64_t n = x.size(axis), m = idx.size(axis);
    Tensor out = Tensor::empty(idx.shape(), x.dtype());
    LSF_DISPATCH_FLOAT(x.dtype(), T, {
        kernels::gather_mid(x.data<T>(), idx.data<int64_t>(), out.data<T>(), outer, n, m, inner);
    });
    if (needs_grad(x))
        record(out, Op::gather, {x}, [idx, shape = x.shape(), outer, n, m, inner](const Tensor& g) -> Grads {
            Tensor dx = Tensor::empty(shape, g.dtype());
            LSF_DISPATCH_FLOAT(g.dtype(), T, {
                kernels::gather_mid_backward(g.data<T>(), idx.data<int64_t>(), dx.data<T>(), outer, n, m, inner);
            });
            return {dx};
        });
    return out;
}

}  // namespace lsf
