// conv2d and conv_transpose2d (PyTorch semantics, groups = 1), forward and backward side by side.
// f32 runs through oneDNN when built with it (lib/kernels/conv2d_onednn.h), everything else (f64
// gradient checks, LSF_WITH_ONEDNN=OFF) through the direct-loop reference (conv2d_ref.h).
// A transposed conv is a conv's backward-data pass: forward = bwd_data(x), its backward data =
// forward conv of the gradient, its backward weights = bwd_weights(src = gradient, diff_dst = x).
// When kernel == stride and padding == 0 (every deblock of OpenPCDet's BaseBEVBackbone) it is GEMMs
// on the NCHW buffers instead, f32 and f64 (lib/kernels/deconv_gemm.h): no layout reorders.
// OpenPCDet: BaseBEVBackbone's Conv2d blocks and ConvTranspose2d deblocks.
#include <memory>
#include <type_traits>

#include "lib/kernels/conv2d_onednn.h"
#include "lib/kernels/conv2d_ref.h"
#include "lib/kernels/deconv_gemm.h"
#include "lib/ops/dispatch.h"
#include "lib/ops/ops.h"

namespace lsf {
namespace {

using kernels::Conv2dShape;

// Opaque copy of a forward input in the fast kernel's layout, reused by the backward pass.
using KeptSrc = std::shared_ptr<uint8_t>;

// y = conv(x, w) + b: the one place that picks the kernel.
template <class T>
void conv_fwd(const Conv2dShape& s, const T* x, const T* w, const T* b, T* y, KeptSrc* keep = nullptr) {
#ifdef LSF_WITH_ONEDNN
    if constexpr (std::is_same_v<T, float>)
        if (kernels::conv2d_fwd_onednn(s, x, w, b, y, keep)) return;
#endif
    kernels::conv2d_fwd_ref(s, x, w, b, y);
}

// dx = bwd_data(dy, w) if dx; dw (+ db) = bwd_weights(x, dy) if dw. db alone: channel sum.
template <class T>
void conv_bwd(const Conv2dShape& s, const T* x, const T* w, const T* dy, T* dx, T* dw, T* db,
              const KeptSrc& kept = nullptr) {
    if (db && !dw) {
        kernels::channel_sum(dy, db, s.B, s.Co, s.Ho * s.Wo);
        db = nullptr;
    }
    if (!dx && !dw) return;
#ifdef LSF_WITH_ONEDNN
    if constexpr (std::is_same_v<T, float>)
        if (kernels::conv2d_bwd_onednn(s, x, w, dy, dx, dw, db, kept.get())) return;
#endif
    if (dx) kernels::conv2d_bwd_data_ref(s, dy, w, dx);
    if (dw) kernels::conv2d_bwd_weights_ref(s, x, dy, dw, db);
}

// The transposed conv that is the backward-data pass of the conv s. Kernel == stride, no padding:
// each input pixel owns a k x k output patch, and the GEMM kernels take it.
bool is_patch_deconv(const Conv2dShape& s) { return s.pad == 0 && s.kh == s.stride && s.kw == s.stride; }
kernels::DeconvPatchShape patch_shape(const Conv2dShape& s) { return {s.B, s.Co, s.Ho, s.Wo, s.Ci, s.stride}; }

// y = conv_transpose(x, w), no bias: the one place that picks the transposed conv's kernel.
template <class T> void deconv_fwd(const Conv2dShape& s, const T* x, const T* w, T* y) {
    if (is_patch_deconv(s)) return kernels::deconv_patch_fwd_gemm(patch_shape(s), x, w, y);
    conv_bwd<T>(s, nullptr, w, x, y, nullptr, nullptr);
}

// dx (if non-null) and dw (if non-null) of y = conv_transpose(x, w) for the gradient dy of y.
template <class T> void deconv_bwd(const Conv2dShape& s, const T* x, const T* w, const T* dy, T* dx, T* dw) {
    if (is_patch_deconv(s)) return kernels::deconv_patch_bwd_gemm(patch_shape(s), x, w, dy, dx, dw);
    if (dx) conv_fwd<T>(s, dy, w, nullptr, dx);
    if (dw) conv_bwd<T>(s, dy, nullptr, x, nullptr, dw, nullptr);
}

template <class T> T* ptr_or_null(Tensor& t) { return t.defined() ? t.data<T>() : nullptr; }
template <class T> const T* ptr_or_null(const Tensor& t) { return t.defined() ? t.data<T>() : nullptr; }

void check_conv_args(const Tensor& x, const Tensor& w, const Tensor& b, int64_t bias_size, int stride, int padding,
                     const char* op) {
    check_float_pair(x, w, op);
    LSF_CHECK(x.dim() == 4 && w.dim() == 4, "%s: expected x (B, C, H, W) and w 4-D, got %s and %s", op,
              x.str().c_str(), w.str().c_str());
    LSF_CHECK(stride >= 1 && padding >= 0, "%s: stride %d, padding %d", op, stride, padding);
    if (b.defined()) {
        check_float_pair(x, b, op);
        check_shape(b, {bias_size}, op);
    }
}

}  // namespace

Tensor conv2d(const Tensor& x, const Tensor& w, const Tensor& b, int stride, int padding) {
    check_conv_args(x, w, b, w.dim() == 4 ? w.size(0) : 0, stride, padding, "conv2d");
    LSF_CHECK(x.size(1) == w.size(1), "conv2d: x %s has %lld channels, weight %s expects %lld", x.str().c_str(),
              (long long)x.size(1), w.str().c_str(), (long long)w.size(1));
    const Conv2dShape s = kernels::conv2d_shape(x.size(0), x.size(1), x.size(2), x.size(3), w.size(0), w.size(2),
                                                w.size(3), stride, padding);
    LSF_CHECK(s.Ho >= 1 && s.Wo >= 1, "conv2d: kernel %s larger than padded input %s", w.str().c_str(), x.str().c_str());
    Tensor y = Tensor::empty({s.B, s.Co, s.Ho, s.Wo}, x.dtype());
    const bool recording = needs_grad(x, w, b);
    KeptSrc kept;  // x in the fast kernel's layout when a weight gradient will be needed
    KeptSrc* keep = recording && w.requires_grad() ? &kept : nullptr;
    LSF_DISPATCH_FLOAT(x.dtype(), T, {
        conv_fwd<T>(s, x.data<T>(), w.data<T>(), ptr_or_null<T>(b), y.data<T>(), keep);
    });
    if (recording) {
        const bool gx = x.requires_grad(), gw = w.requires_grad(), gb = b.defined() && b.requires_grad();
        record(y, Op::conv2d, {x, w, b}, [s, xs = x.detach(), ws = w.detach(), gx, gw, gb, kept](const Tensor& g) -> Grads {
            Tensor dx = gx ? Tensor::empty(xs.shape(), g.dtype()) : Tensor();
            Tensor dw = gw ? Tensor::empty(ws.shape(), g.dtype()) : Tensor();
            Tensor db = gb ? Tensor::empty({s.Co}, g.dtype()) : Tensor();
            LSF_DISPATCH_FLOAT(g.dtype(), T, {
                conv_bwd<T>(s, xs.data<T>(), ws.data<T>(), g.data<T>(), ptr_or_null<T>(dx), ptr_or_null<T>(dw),
                            ptr_or_null<T>(db), kept);
            });
            return {dx, dw, db};
        });
    }
    return y;
}

Tensor conv_transpose2d(const Tensor& x, const Tensor& w, const Tensor& b, int stride, int padding) {
    check_conv_args(x, w, b, w.dim() == 4 ? w.size(1) : 0, stride, padding, "conv_transpose2d");
    LSF_CHECK(x.size(1) == w.size(0), "conv_transpose2d: x %s has %lld channels, weight %s (Ci, Co, kh, kw) expects %lld",
              x.str().c_str(), (long long)x.size(1), w.str().c_str(), (long long)w.size(0));
    const int64_t Ho = (x.size(2) - 1) * stride - 2 * padding + w.size(2);
    const int64_t Wo = (x.size(3) - 1) * stride - 2 * padding + w.size(3);
    LSF_CHECK(Ho >= 1 && Wo >= 1, "conv_transpose2d: empty output for x %s, w %s, stride %d, padding %d",
              x.str().c_str(), w.str().c_str(), stride, padding);
    // The convolution whose backward-data pass this is: input (B, Co, Ho, Wo) -> output x's shape.
    const Conv2dShape s = kernels::conv2d_shape(x.size(0), w.size(1), Ho, Wo, w.size(0), w.size(2), w.size(3),
                                                stride, padding);
    Tensor y = Tensor::empty({s.B, s.Ci, Ho, Wo}, x.dtype());
    LSF_DISPATCH_FLOAT(x.dtype(), T, {
        deconv_fwd<T>(s, x.data<T>(), w.data<T>(), y.data<T>());
        if (b.defined()) kernels::add_channel_bias(y.data<T>(), b.data<T>(), s.B, s.Ci, Ho * Wo);
    });
    if (needs_grad(x, w, b)) {
        const bool gx = x.requires_grad(), gw = w.requires_grad(), gb = b.defined() && b.requires_grad();
        record(y, Op::conv_transpose2d, {x, w, b},
               [s, xs = x.detach(), ws = w.detach(), gx, gw, gb](const Tensor& g) -> Grads {
                   Tensor dx = gx ? Tensor::empty(xs.shape(), g.dtype()) : Tensor();
                   Tensor dw = gw ? Tensor::empty(ws.shape(), g.dtype()) : Tensor();
                   Tensor db = gb ? Tensor::empty({s.Ci}, g.dtype()) : Tensor();
                   LSF_DISPATCH_FLOAT(g.dtype(), T, {
                       deconv_bwd<T>(s, xs.data<T>(), ws.data<T>(), g.data<T>(), ptr_or_null<T>(dx),
                                     ptr_or_null<T>(dw));
                       if (gb) kernels::channel_sum(g.data<T>(), db.data<T>(), s.B, s.Ci, s.H * s.W);
                   });
                   return {dx, dw, db};
               });
    }
    return y;
}

}  // namespace lsf
