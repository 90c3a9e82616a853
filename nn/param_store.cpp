// ParamStore packing and gradient views (see param_store.h).
#include "nn/param_store.h"

#include <cstring>

namespace lsf::nn {
namespace {
constexpr int64_t kAlign = 16;  // floats = 64 bytes

// A view of `numel` elements at `offset` inside `arena`'s storage with shape `shape`.
std::shared_ptr<TensorImpl> make_view(const Tensor& arena, int64_t offset, const Shape& shape) {
    auto impl = std::make_shared<TensorImpl>();
    impl->dtype = DType::f32;
    impl->shape = shape;
    impl->numel = shape_numel(shape);
    impl->storage = arena.impl().storage;
    impl->offset_bytes = arena.impl().offset_bytes + size_t(offset) * sizeof(float);
    return impl;
}
}  // namespace

ParamStore::ParamStore(Module& model) {
    std::vector<NamedTensor> params = model.named_parameters();
    int64_t total = 0;
    for (const NamedTensor& p : params) {
        LSF_CHECK(p.tensor.dtype() == DType::f32, "ParamStore: parameter '%s' is %s; only f32 models are packed",
                  p.name.c_str(), p.tensor.str().c_str());
        LSF_CHECK(p.tensor.is_leaf(), "ParamStore: parameter '%s' is not a leaf", p.name.c_str());
        slots_.push_back({p.name, p.tensor, Tensor(), total, p.tensor.numel()});
        total += (p.tensor.numel() + kAlign - 1) / kAlign * kAlign;
    }
    for (size_t i = 0; i < slots_.size(); ++i)
        for (size_t j = 0; j < i; ++j)
            LSF_CHECK(slots_[i].param.impl_ptr() != slots_[j].param.impl_ptr(),
                      "ParamStore: '%s' and '%s' are the same tensor (shared parameters are not supported)",
                      slots_[i].name.c_str(), slots_[j].name.c_str());
    arena_size_ = total;
    data_ = Tensor::zeros({total});
    grad_ = Tensor::zeros({total});
    for (ParamSlot& s : slots_) {
        TensorImpl& impl = s.param.impl();
        std::memcpy(data_.data<float>() + s.offset, impl.data(), size_t(s.numel) * sizeof(float));
        impl.storage = data_.impl().storage;  // every handle to this parameter now sees the arena
        impl.offset_bytes = data_.impl().offset_bytes + size_t(s.offset) * sizeof(float);
        impl.grad.reset();
        s.grad = Tensor(make_view(grad_, s.offset, impl.shape));
        impl.grad = s.grad.impl_ptr();
    }
}

const ParamSlot* ParamStore::find(const std::string& name) const {
    for (const ParamSlot& s : slots_)
        if (s.name == name) return &s;
    return nullptr;
}

int64_t ParamStore::num_parameters() const {
    int64_t n = 0;
    for (const ParamSlot& s : slots_) n += s.numel;
    return n;
}

Tensor ParamStore::view(const Tensor& arena, const ParamSlot& slot) const {
    LSF_CHECK(arena.dtype() == DType::f32 && arena.numel() == arena_size_,
              "ParamStore::view: arena must be f32 (%lld), got %s", (long long)arena_size_, arena.str().c_str());
    return Tensor(make_view(arena, slot.offset, slot.param.shape()));
}

Tensor ParamStore::new_arena() const { return Tensor::zeros({arena_size_}); }

void ParamStore::zero_grad() {
    std::memset(grad_.raw(), 0, grad_.nbytes());
    for (ParamSlot& s : slots_) s.param.impl().grad = s.grad.impl_ptr();
}

void ParamStore::check_attached() const {
    for (const ParamSlot& s : slots_) {
        const TensorImpl& impl = s.param.impl();
        LSF_CHECK(impl.data() == static_cast<const void*>(data_.data<float>() + s.offset),
                  "parameter '%s' no longer lives in the ParamStore arena (its storage was replaced)", s.name.c_str());
        LSF_CHECK(impl.grad == s.grad.impl_ptr(),
                  "parameter '%s': its gradient is detached from the grad arena (Tensor::zero_grad() was called "
                  "on it?); use ParamStore::zero_grad()",
                  s.name.c_str());
    }
}

}  // namespace lsf::nn
