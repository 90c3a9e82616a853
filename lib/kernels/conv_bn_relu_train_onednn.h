// Training-mode chains of [Conv2d (no bias) -> BatchNorm2d (batch statistics) -> ReLU] layers through
// oneDNN with the activations kept in oneDNN's blocked layout (nChw16c) from layer to layer, forward
// and backward: the NCHW input is reordered once, the output once, the incoming gradient once and the
// input gradient once, instead of around every convolution. BN + ReLU runs on the blocked layout
// (lib/kernels/bn_blocked.h, statistics in double, thread-count independent). This is one level of
// OpenPCDet BaseBEVBackbone's blocks in training; tested against the layer-by-layer autograd ops
// (tests/nn/test_fused.cpp). Only compiled with LSF_WITH_ONEDNN.
// bf16 = true: the mixed-precision training chain (docs/performance.md, "bf16 training"): every conv
// input and weight rounded to bf16 (oneDNN reorders, round to nearest even), convolutions in bf16 with
// f32 accumulation and f32 destination, BN + ReLU and its backward in f32 (statistics in double), the
// BN gradient rounded to bf16 for backward-data (f32 diff_src) and backward-weights (f32 diff_weights).
// The saved conv inputs are bf16; the weights and every gradient stay f32 (tests/nn/test_fused_bf16.cpp).
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#ifdef LSF_WITH_ONEDNN
namespace lsf::kernels {

struct ConvBnLayer {
    int64_t ci = 0, co = 0;
    int k = 3, stride = 1, pad = 1;
    double eps = 1e-3;
    const float* w = nullptr;      // (co, ci, k, k), PyTorch layout
    const float* gamma = nullptr;  // (co)
    const float* beta = nullptr;   // (co)
};

// What the backward pass needs from one forward: every layer's blocked input, conv output and
// output (the ReLU mask), and its batch statistics. Opaque; owned by the autograd node.
struct ConvBnChainSaved;

struct ConvBnChainForward {
    std::shared_ptr<uint8_t> y;              // (B, co_last, Ho, Wo) NCHW f32, from the caching allocator
    int64_t Ho = 0, Wo = 0;
    std::vector<std::vector<double>> mean, var;  // per layer: batch mean and biased variance (co)
    std::shared_ptr<ConvBnChainSaved> saved;
};

// x (B, C, H, W) NCHW -> *out. Returns false (out untouched) when the layers do not chain
// (ci of a layer != co of the previous one, or != C), a co is not a multiple of 16 or oneDNN has no
// primitive for a layer (with bf16: no native AVX512_BF16 / AMX kernel, never its reference loops
// or its bf16 emulation on plain AVX-512).
bool conv_bn_relu_chain_forward_train(int64_t B, int64_t C, int64_t H, int64_t W, const float* x,
                                      const std::vector<ConvBnLayer>& layers, ConvBnChainForward* out,
                                      bool bf16 = false);

// Gradients of one forward (the same `layers`, with the same weights): dy (B, co_last, Ho, Wo) NCHW
// -> dx (B, C, H, W) NCHW (skipped when null), and per layer dw[l] (co, ci, k, k), dgamma[l] and
// dbeta[l] (co), all overwritten.
void conv_bn_relu_chain_backward_train(const ConvBnChainSaved& saved, const std::vector<ConvBnLayer>& layers,
                                       const float* dy, float* dx, const std::vector<float*>& dw,
                                       const std::vector<float*>& dgamma, const std::vector<float*>& dbeta);

// Number of chain plans created so far (tests check that the fused path ran).
int conv_bn_relu_chain_plan_count();

}  // namespace lsf::kernels
#endif
