// ParamStore: every parameter of a model packed into one flat f32 arena, with a gradient arena of
// the same layout (llm.c's design, docs/DEVELOPING.md). After packing, each parameter tensor is a view
// into the arena and its .grad() is a view into the grad arena, so autograd's "+=" accumulates in
// place, zero_grad is one memset and an optimizer step is one loop over contiguous memory.
// Segments are 64-byte aligned (padding is zero in both arenas and stays zero under every
// optimizer here). Build one ParamStore per model, after the model is complete.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "nn/module.h"

namespace lsf::nn {

struct ParamSlot {
    std::string name;  // state_dict key, e.g. "backbone_2d.blocks.0.1.weight"
    Tensor param;      // view into the parameter arena
    Tensor grad;       // view into the gradient arena (attached as param's .grad())
    int64_t offset;    // first element inside the arenas
    int64_t numel;
};

class ParamStore {
public:
    explicit ParamStore(Module& model);  // moves every parameter's data into the arena
    ParamStore(const ParamStore&) = delete;
    ParamStore& operator=(const ParamStore&) = delete;

    const std::vector<ParamSlot>& slots() const { return slots_; }
    const ParamSlot* find(const std::string& name) const;
    int64_t num_parameters() const;                     // sum of numel (no padding)
    int64_t arena_size() const { return arena_size_; }  // floats, including alignment padding
    float* data() { return data_.data<float>(); }
    float* grad() { return grad_.data<float>(); }
    const float* grad() const { return grad_.data<float>(); }

    // A tensor of `slot`'s shape viewing `arena` (any f32 tensor of arena_size(): optimizer state).
    Tensor view(const Tensor& arena, const ParamSlot& slot) const;
    Tensor new_arena() const;  // zeros(arena_size()) f32, for optimizer state

    void zero_grad();  // memset the grad arena and re-attach the grad views
    // Throws naming the parameter when its data or grad no longer points into the arenas (e.g.
    // Tensor::zero_grad() dropped the view, so backward allocated a gradient the optimizer
    // cannot see). Optimizers call it before every step.
    void check_attached() const;

private:
    std::vector<ParamSlot> slots_;
    Tensor data_, grad_;  // (arena_size) f32
    int64_t arena_size_ = 0;
};

}  // namespace lsf::nn
