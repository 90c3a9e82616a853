// reshape: a view sharing storage (tensors are always contiguous); backward reshapes back.
#include "lib/ops/ops.h"

namespace lsf {

Tensor reshape(const Tensor& x, const Shape& shape_in) {
    Shape shape = shape_in;
    int64_t known = 1, infer = -1;
    for (size_t i = 0; i < shape.size(); ++i) {
        if (shape[i] == -1) {
            LSF_CHECK(infer < 0, "reshape: more than one -1 in %s", shape_str(shape_in).c_str());
            infer = int64_t(i);
        } else {
            known *= shape[i];
        }
    }
    if (infer >= 0) {
        LSF_CHECK(known > 0 && x.numel() % known == 0, "reshape: cannot view %s as %s", x.str().c_str(),
                  shape_str(shape_in).c_str());
        shape[size_t(infer)] = x.numel() / known;
    }
    LSF_CHECK(shape_numel(shape) == x.numel(), "reshape: cannot view %s as %s", x.str().c_str(),
              shape_str(shape_in).c_str());
    Tensor out = x.detach();
    out.impl().shape = shape;
    if (needs_grad(x))
        record(out, Op::reshape, {x}, [in = x.shape()](const Tensor& g) -> Grads { return {reshape(g, in)}; });
    return out;
}

}  // namespace lsf

namespace lsf {
namespace {

// out = x with axes reordered: out.shape[i] = x.shape[perm[i]]. No autograd.
template <class T> void permute_kernel(const T* x, T* out, const Shape& in_shape, const std::vector<int64_t>& perm) {
    const size_t rank = in_shape.size();
    std::vector<int64_t> in_stride(rank, 1), out_shape(rank);
    for (size_t d = rank - 1; d-- > 0;) in_stride[d] = in_stride[d + 1] * in_shape[d + 1];
    for (size_t d = 0; d < rank; ++d) out_shape[d] = in_shape[size_t(perm[d])];
    const int64_t inner = out_shape[rank - 1], step = in_stride[size_t(perm[rank - 1])];
    const int64_t rows = shape_numel(in_shape) / std::max<int64_t>(inner, 1);
#pragma omp parallel for schedule(static) if (rows * inner > 65536)
    for (int64_t r = 0; r < rows; ++r) {
        int64_t rem = r, src = 0;
        for (size_t d = rank - 1; d-- > 0;) {
            src += (rem % out_shape[d]) * in_stride[size_t(perm[d])];
            rem /= out_shape[d];
        }
        T* o = out + r * inner;
        for (int64_t i = 0; i < inner; ++i) o[i] = x[src + i * step];
    }
}

}  // namespace

Tensor permute(const Tensor& x, const std::vector<int64_t>& perm_in) {
    const int64_t rank = x.dim();
    LSF_CHECK(int64_t(perm_in.size()) == rank, "permute: %zu axes for %s", perm_in.size(), x.str().c_str());
    std::vector<int64_t> perm(perm_in.size()), inverse(perm_in.size(), -1);
    Shape out_shape(static_cast<size_t>(rank), 0);
    for (int64_t d = 0; d < rank; ++d) {
        int64_t p = perm_in[size_t(d)] < 0 ? perm_in[size_t(d)] + rank : perm_in[size_t(d)];
        LSF_CHECK(p >= 0 && p < rank && inverse[size_t(p)] < 0, "permute: bad permutation for %s", x.str().c_str());
        perm[size_t(d)] = p;
        inverse[size_t(p)] = d;
        out_shape[size_t(d)] = x.shape()[size_t(p)];
    }
    Tensor out = Tensor::empty(out_shape, x.dtype());
    if (rank == 0 || x.numel() == 0) {
        if (rank == 0) out.copy_from(x);
    } else {
        switch (x.dtype()) {
            case DType::f32: permute_kernel(x.data<float>(), out.data<float>(), x.shape(), perm); break;
            case DType::f64: permute_kernel(x.data<double>(), out.data<double>(), x.shape(), perm); break;
            case DType::i32: permute_kernel(x.data<int32_t>(), out.data<int32_t>(), x.shape(), perm); break;
            case DType::i64: permute_kernel(x.data<int64_t>(), out.data<int64_t>(), x.shape(), perm); break;
            case DType::u8: permute_kernel(x.data<uint8_t>(), out.data<uint8_t>(), x.shape(), perm); break;
        }
    }
    if (needs_grad(x))
        record(out, Op::permute, {x}, [inverse](const Tensor& g) -> Grads { return {permute(g, inverse)}; });
    return out;
}

}  // namespace lsf
