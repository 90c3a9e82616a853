// Tensor: a contiguous, row-major, 64-byte aligned n-d array with an optional autograd history.
// Dtypes: f32 for work, f64 for gradient checks, i32/i64 for indices, u8 for masks and beam ids.
// A Tensor is a cheap handle (shared_ptr to TensorImpl): copies share storage, like PyTorch.
// Gradients: set_requires_grad(true) on leaves; ops record a Node (lib/autograd/autograd.h) only when
// grad mode is on and an input requires grad; lsf::backward(loss) (autograd.h) fills leaf .grad().
// lib/core includes neither lib/autograd nor lib/ops: the dependency runs core <- autograd <- ops.
#pragma once
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <string>
#include <vector>

#include "lib/core/check.h"

namespace lsf {

enum class DType : uint8_t { f32, f64, i32, i64, u8 };
size_t dtype_size(DType t);
const char* dtype_name(DType t);

using Shape = std::vector<int64_t>;
std::string shape_str(const Shape& s);  // "(2, 3, 4)"
int64_t shape_numel(const Shape& s);

template <class T> struct dtype_of;
template <> struct dtype_of<float> { static constexpr DType value = DType::f32; };
template <> struct dtype_of<double> { static constexpr DType value = DType::f64; };
template <> struct dtype_of<int32_t> { static constexpr DType value = DType::i32; };
template <> struct dtype_of<int64_t> { static constexpr DType value = DType::i64; };
template <> struct dtype_of<uint8_t> { static constexpr DType value = DType::u8; };

struct Node;  // lib/autograd/autograd.h

struct TensorImpl {
    DType dtype = DType::f32;
    Shape shape;
    int64_t numel = 0;
    std::shared_ptr<uint8_t> storage;  // 64-byte aligned, shared by views (reshape, detach)
    size_t offset_bytes = 0;           // start of this tensor inside storage
    bool requires_grad = false;
    std::shared_ptr<TensorImpl> grad;  // accumulated gradient of a leaf, same shape and dtype
    std::shared_ptr<Node> grad_fn;     // the recorded op that produced this tensor (non-leaf)
    void* data() const { return storage.get() + offset_bytes; }
};

class Tensor {
public:
    Tensor() = default;
    explicit Tensor(std::shared_ptr<TensorImpl> impl) : impl_(std::move(impl)) {}

    // ---- creation (memory from the caching allocator, lib/core/allocator.h) ----
    static Tensor empty(const Shape& shape, DType dtype = DType::f32);  // uninitialised
    // A tensor over existing storage (64-byte aligned, at least numel(shape) elements), e.g. a
    // buffer a kernel filled from the caching allocator.
    static Tensor from_storage(std::shared_ptr<uint8_t> storage, const Shape& shape, DType dtype = DType::f32);
    static Tensor zeros(const Shape& shape, DType dtype = DType::f32);
    static Tensor full(const Shape& shape, double value, DType dtype = DType::f32);
    static Tensor ones(const Shape& shape, DType dtype = DType::f32) { return full(shape, 1.0, dtype); }
    template <class T> static Tensor from_vector(const std::vector<T>& v, const Shape& shape);
    template <class T> static Tensor scalar(T v) { return from_vector<T>({v}, {}); }

    // ---- metadata ----
    bool defined() const { return impl_ != nullptr; }
    DType dtype() const { return impl().dtype; }
    const Shape& shape() const { return impl().shape; }
    int64_t dim() const { return int64_t(impl().shape.size()); }
    int64_t size(int64_t axis) const;  // negative axis counts from the end
    int64_t numel() const { return impl().numel; }
    size_t nbytes() const { return size_t(numel()) * dtype_size(dtype()); }
    std::string str() const;  // "f32(2, 3)"

    // ---- raw data (checks the dtype) ----
    template <class T> T* data();
    template <class T> const T* data() const;
    void* raw() const { return impl().data(); }
    template <class T> std::vector<T> to_vector() const;
    double item() const;  // a one-element tensor's value as double

    // ---- copies and views (no history) ----
    Tensor clone() const;            // deep copy, no autograd history
    Tensor to(DType dtype) const;    // converted copy, no autograd history
    Tensor detach() const;           // shares storage, no history, requires_grad = false
    void copy_from(const Tensor& src);  // same shape and dtype; no history
    void fill(double value);

    // ---- autograd ----
    bool requires_grad() const { return impl().requires_grad; }
    Tensor& set_requires_grad(bool on = true);
    Tensor grad() const;    // undefined Tensor when no gradient has been accumulated
    void zero_grad();       // drops the accumulated gradient
    bool is_leaf() const { return impl().grad_fn == nullptr; }

    TensorImpl& impl() const {
        LSF_CHECK(impl_ != nullptr, "use of an undefined Tensor");
        return *impl_;
    }
    const std::shared_ptr<TensorImpl>& impl_ptr() const { return impl_; }

private:
    std::shared_ptr<TensorImpl> impl_;
};

// Shape checks at API boundaries: LSF_CHECK_SHAPE(x, {B, C, -1, -1}) (-1 = any size).
void check_shape(const Tensor& t, const Shape& expected, const char* what);
void check_dtype(const Tensor& t, DType expected, const char* what);
void check_same_shape(const Tensor& a, const Tensor& b, const char* what);

// ---------------- template definitions ----------------
template <class T> T* Tensor::data() {
    LSF_CHECK(dtype() == dtype_of<T>::value, "tensor is %s, accessed as %s", dtype_name(dtype()),
              dtype_name(dtype_of<T>::value));
    return static_cast<T*>(impl().data());
}
template <class T> const T* Tensor::data() const {
    LSF_CHECK(dtype() == dtype_of<T>::value, "tensor is %s, accessed as %s", dtype_name(dtype()),
              dtype_name(dtype_of<T>::value));
    return static_cast<const T*>(impl().data());
}
template <class T> Tensor Tensor::from_vector(const std::vector<T>& v, const Shape& shape) {
    LSF_CHECK(int64_t(v.size()) == shape_numel(shape), "from_vector: %zu values for shape %s", v.size(),
              shape_str(shape).c_str());
    Tensor t = empty(shape, dtype_of<T>::value);
    T* p = t.data<T>();
    for (size_t i = 0; i < v.size(); ++i) p[i] = v[i];
    return t;
}
template <class T> std::vector<T> Tensor::to_vector() const {
    const T* p = data<T>();
    return std::vector<T>(p, p + numel());
}

}  // namespace lsf
