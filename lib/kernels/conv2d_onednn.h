// 2-D convolution through oneDNN (f32, NCHW/OIHW user buffers, groups = 1): forward, backward data
// and backward weights (+ bias). Primitives are created once per shape and kept in a small cache;
// user buffers are reordered to the layout oneDNN picks (nChw16c, blocked weights) and back, with
// the blocked intermediates drawn from the engine's caching allocator (no fresh pages per call).
// Tested against conv2d_ref.h (tests/core/test_conv.cpp). Only compiled with LSF_WITH_ONEDNN.
#pragma once
#include <cstdint>
#include <memory>

#include "lib/kernels/conv2d_ref.h"

#ifdef LSF_WITH_ONEDNN
namespace lsf::kernels {

// Each returns false (and does nothing) when oneDNN has no primitive for the shape: use the reference.
// y = conv(x, w) + b (b may be null). If keep_src is given it receives x in oneDNN's layout (or
// stays empty when no reorder was needed), for conv2d_bwd_onednn to skip reordering x again.
bool conv2d_fwd_onednn(const Conv2dShape& s, const float* x, const float* w, const float* b, float* y,
                       std::shared_ptr<uint8_t>* keep_src = nullptr);
// dx = backward data of dy (overwrites).
bool conv2d_bwd_data_onednn(const Conv2dShape& s, const float* dy, const float* w, float* dx);
// dw (and db if non-null) = backward weights (overwrites).
bool conv2d_bwd_weights_onednn(const Conv2dShape& s, const float* x, const float* dy, float* dw, float* db);
// Both backward passes sharing one reorder of dy; dx or dw may be null to skip that pass.
// x_kept: the keep_src buffer of the forward pass (may be null).
bool conv2d_bwd_onednn(const Conv2dShape& s, const float* x, const float* w, const float* dy, float* dx, float* dw,
                       float* db, const uint8_t* x_kept = nullptr);
// Number of primitive sets created so far (the cache test checks reuse).
int conv2d_onednn_cache_size();

// The benchmark baseline: oneDNN's own convolution with src/weights/dst already in the layouts it
// prefers (no reorders, no copies), seeded random data. forward() and backward() run one pass each.
class Conv2dOnednnDirect {
public:
    Conv2dOnednnDirect(const Conv2dShape& s, bool bias);
    ~Conv2dOnednnDirect();
    void forward();
    void backward();  // backward data + backward weights (+ bias when it has one)
    const char* impl_name() const;  // e.g. "jit:avx512_core"
private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace lsf::kernels
#endif
