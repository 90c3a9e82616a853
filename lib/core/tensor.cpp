// Tensor creation, metadata and copies (see tensor.h). Arithmetic lives in lib/ops/.
#include "lib/core/tensor.h"

#include <cstring>

#include "lib/core/allocator.h"

namespace lsf {

size_t dtype_size(DType t) {
    switch (t) {
        case DType::f32: return 4;
        case DType::f64: return 8;
        case DType::i32: return 4;
        case DType::i64: return 8;
        case DType::u8: return 1;
    }
    return 0;
}

const char* dtype_name(DType t) {
    switch (t) {
        case DType::f32: return "f32";
        case DType::f64: return "f64";
        case DType::i32: return "i32";
        case DType::i64: return "i64";
        case DType::u8: return "u8";
    }
    return "?";
}

std::string shape_str(const Shape& s) {
    std::string out = "(";
    for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
    return out + ")";
}

int64_t shape_numel(const Shape& s) {
    int64_t n = 1;
    for (int64_t d : s) {
        LSF_CHECK(d >= 0, "negative dimension in shape %s", shape_str(s).c_str());
        n *= d;
    }
    return n;
}

Tensor Tensor::from_storage(std::shared_ptr<uint8_t> storage, const Shape& shape, DType dtype) {
    LSF_CHECK(storage != nullptr, "Tensor::from_storage: no storage for shape %s", shape_str(shape).c_str());
    auto impl = std::make_shared<TensorImpl>();
    impl->dtype = dtype;
    impl->shape = shape;
    impl->numel = shape_numel(shape);
    impl->storage = std::move(storage);
    return Tensor(std::move(impl));
}

Tensor Tensor::empty(const Shape& shape, DType dtype) {
    const int64_t n = shape_numel(shape);
    return from_storage(allocate_storage(std::max<size_t>(1, size_t(n) * dtype_size(dtype))), shape, dtype);
}

Tensor Tensor::zeros(const Shape& shape, DType dtype) {
    Tensor t = empty(shape, dtype);
    std::memset(t.raw(), 0, t.nbytes());
    return t;
}

Tensor Tensor::full(const Shape& shape, double value, DType dtype) {
    Tensor t = empty(shape, dtype);
    t.fill(value);
    return t;
}

void Tensor::fill(double v) {
    int64_t n = numel();
    switch (dtype()) {
        case DType::f32: { float* p = data<float>(); for (int64_t i = 0; i < n; ++i) p[i] = float(v); break; }
        case DType::f64: { double* p = data<double>(); for (int64_t i = 0; i < n; ++i) p[i] = v; break; }
        case DType::i32: { int32_t* p = data<int32_t>(); for (int64_t i = 0; i < n; ++i) p[i] = int32_t(v); break; }
        case DType::i64: { int64_t* p = data<int64_t>(); for (int64_t i = 0; i < n; ++i) p[i] = int64_t(v); break; }
        case DType::u8: { uint8_t* p = data<uint8_t>(); for (int64_t i = 0; i < n; ++i) p[i] = uint8_t(v); break; }
    }
}

int64_t Tensor::size(int64_t axis) const {
    int64_t d = dim();
    int64_t a = axis < 0 ? axis + d : axis;
    LSF_CHECK(a >= 0 && a < d, "axis %lld out of range for %s", (long long)axis, str().c_str());
    return shape()[size_t(a)];
}

std::string Tensor::str() const {
    if (!defined()) return "undefined";
    return std::string(dtype_name(dtype())) + shape_str(shape());
}

double Tensor::item() const {
    LSF_CHECK(numel() == 1, "item() on %s", str().c_str());
    switch (dtype()) {
        case DType::f32: return *data<float>();
        case DType::f64: return *data<double>();
        case DType::i32: return *data<int32_t>();
        case DType::i64: return double(*data<int64_t>());
        case DType::u8: return *data<uint8_t>();
    }
    return 0;
}

Tensor Tensor::clone() const {
    Tensor t = empty(shape(), dtype());
    std::memcpy(t.raw(), raw(), nbytes());
    return t;
}

template <class D, class S> static void convert(D* d, const S* s, int64_t n) {
    for (int64_t i = 0; i < n; ++i) d[i] = D(s[i]);
}

template <class S> static void convert_to(Tensor& out, const S* s, int64_t n) {
    switch (out.dtype()) {
        case DType::f32: convert(out.data<float>(), s, n); break;
        case DType::f64: convert(out.data<double>(), s, n); break;
        case DType::i32: convert(out.data<int32_t>(), s, n); break;
        case DType::i64: convert(out.data<int64_t>(), s, n); break;
        case DType::u8: convert(out.data<uint8_t>(), s, n); break;
    }
}

Tensor Tensor::to(DType dt) const {
    if (dt == dtype()) return clone();
    Tensor out = empty(shape(), dt);
    int64_t n = numel();
    switch (dtype()) {
        case DType::f32: convert_to(out, data<float>(), n); break;
        case DType::f64: convert_to(out, data<double>(), n); break;
        case DType::i32: convert_to(out, data<int32_t>(), n); break;
        case DType::i64: convert_to(out, data<int64_t>(), n); break;
        case DType::u8: convert_to(out, data<uint8_t>(), n); break;
    }
    return out;
}

Tensor Tensor::detach() const {
    auto impl = std::make_shared<TensorImpl>();
    impl->dtype = dtype();
    impl->shape = shape();
    impl->numel = numel();
    impl->storage = this->impl().storage;
    impl->offset_bytes = this->impl().offset_bytes;
    return Tensor(std::move(impl));
}

void Tensor::copy_from(const Tensor& src) {
    check_same_shape(*this, src, "copy_from");
    check_dtype(src, dtype(), "copy_from");
    std::memcpy(raw(), src.raw(), nbytes());
}

Tensor& Tensor::set_requires_grad(bool on) {
    LSF_CHECK(!on || dtype() == DType::f32 || dtype() == DType::f64,
              "only floating tensors can require grad, got %s", str().c_str());
    LSF_CHECK(is_leaf(), "set_requires_grad on a non-leaf tensor (use detach())");
    impl().requires_grad = on;
    return *this;
}

Tensor Tensor::grad() const { return impl().grad ? Tensor(impl().grad) : Tensor(); }
void Tensor::zero_grad() { impl().grad.reset(); }

void check_shape(const Tensor& t, const Shape& expected, const char* what) {
    bool ok = t.defined() && t.dim() == int64_t(expected.size());
    for (size_t i = 0; ok && i < expected.size(); ++i) ok = expected[i] < 0 || expected[i] == t.shape()[i];
    if (!ok) {
        std::string e = "(";
        for (size_t i = 0; i < expected.size(); ++i)
            e += (i ? ", " : "") + (expected[i] < 0 ? std::string("*") : std::to_string(expected[i]));
        LSF_FAIL("%s: expected shape %s), got %s", what, e.c_str(), t.str().c_str());
    }
}

void check_dtype(const Tensor& t, DType expected, const char* what) {
    LSF_CHECK(t.dtype() == expected, "%s: expected %s, got %s", what, dtype_name(expected), t.str().c_str());
}

void check_same_shape(const Tensor& a, const Tensor& b, const char* what) {
    LSF_CHECK(a.shape() == b.shape(), "%s: shapes differ: %s vs %s", what, a.str().c_str(), b.str().c_str());
}

}  // namespace lsf
