// The int8 inference chain (docs/performance.md, "int8 inference"): OpenPCDet BaseBEVBackbone's
// blocks + deblocks in eval mode (BN folded, as the f32 and bf16 chains of conv2d_chain_onednn.h)
// with post-training quantisation:
//   - activations u8 with one step per tensor (real value = q * step, q in [0, 255]); the steps come
//     from a calibration: step = max / 255 of the activation's range over a few f32 forwards
//     (ChainStats of conv2d_chain_onednn.h). The chain input and every block conv output are
//     post-ReLU, so >= 0;
//   - weights s8 per output channel, symmetric: wstep[o] = max |w'[o, :]| / 127,
//     q = nearbyint(w' / wstep[o]) (w' the BN-folded f32 weight);
//   - products accumulated exactly in s32; then y = (float(acc) + bias_acc[o]) * out_scale[o], the
//     bias in accumulator units (bias_acc = b' / (xstep wstep[o])) and out_scale = xstep wstep[o] /
//     ystep (oneDNN 2.x's int8 convolution: the bias before the output scales), ReLU, and for a u8
//     destination nearbyint (round half to even) saturated to [0, 255]. The deblocks' destinations
//     are f32 (ystep = 1), so spatial_features_2d is f32 as in the other chains.
// Two implementations side by side: int8_chain_forward_ref (plain loops over NCHW, the arithmetic
// above, the oracle of the tests) and Int8ChainOnednn (oneDNN 2.x u8 x s8 convolutions, nhwc u8
// activations from layer to layer, brgconv:avx512_core_vnni on a CPU with AVX512_VNNI; a primitive
// that would fall to oneDNN's reference implementation is refused). Tested in tests/nn/test_fused.cpp.
#pragma once
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#ifdef LSF_WITH_ONEDNN
#include "lib/kernels/conv2d_chain_onednn.h"

namespace lsf::kernels {

// q = nearbyint(x * inv_step) saturated to [0, 255] (the reorder f32 -> u8 of oneDNN).
uint8_t quantize_u8(float x, float inv_step);
// Symmetric per-row s8 quantisation of w (rows, n): step[r] = max |w[r, :]| / 127 (1 when the row
// is zero), q = nearbyint(w / step[r]) in [-127, 127].
void quantize_rows_s8(const float* w, int64_t rows, int64_t n, int8_t* q, float* step);

struct Int8Conv {  // a conv (or a deblock as a 1x1 conv) with quantised weights and folded BN
    int64_t ci = 0, co = 0;
    int k = 1, stride = 1, pad = 0;
    bool relu = true;
    bool u8_out = true;          // false: f32 destination (the deblocks)
    std::vector<int8_t> w;       // (co, ci, k, k)
    std::vector<float> bias_acc;   // (co), accumulator units
    std::vector<float> out_scale;  // (co)
};

struct Int8Level {
    std::vector<Int8Conv> block;
    Int8Conv up;  // the deblock (k = stride transposed conv) as a 1x1 conv, channel c = o k k + a k + b
    int k = 1;
    int64_t deco = 0, out_c0 = 0;  // deblock output channels and their offset in the output
    float out_step = 1.f;          // step of the block output (the f32 block_outputs = q * out_step)
};

struct Int8Chain {
    float x_step = 1.f;  // step of the chain input
    std::vector<Int8Level> levels;
    int64_t Ctot = 0;
};

// The quantised chain of f32 `levels` (the same ChainLevel the f32 chain runs) and the calibrated
// maxima: act_max = {input, then every block conv's output in chain order} (ChainStats::act_max).
// Errors (lsf::Error) when the sizes disagree or a block conv has no ReLU (u8 cannot hold it).
Int8Chain quantize_chain(const std::vector<ChainLevel>& levels, int64_t Ctot, const std::vector<float>& act_max);

// Reference: x (B, C, H, W) f32 NCHW -> out (B, Ctot, Ho, Wo) f32 and, when block_out is not null,
// every level's block output dequantised (B, co, h, w).
void int8_chain_forward_ref(const Int8Chain& q, int64_t B, int64_t C, int64_t H, int64_t W, const float* x,
                            int64_t Ho, int64_t Wo, float* out, std::vector<std::vector<float>>* block_out);

// The oneDNN chain: primitives with the output scales baked in and the weights reordered once, per
// input shape (built on first use). forward returns false and says why when oneDNN has no JIT
// int8 primitive for a layer. Runs are serialised.
class Int8ChainOnednn {
public:
    explicit Int8ChainOnednn(Int8Chain q);
    ~Int8ChainOnednn();
    bool forward(int64_t B, int64_t C, int64_t H, int64_t W, const float* x, int64_t Ho, int64_t Wo,
                 ChainOutput* result, std::string* why);
    const Int8Chain& chain() const { return q_; }
    // The oneDNN implementation of each convolution of the last built shape ("brgconv:avx512_core_vnni", ...).
    std::vector<std::string> implementations() const;

    struct Plan;

private:
    Int8Chain q_;
    std::mutex mu_;
    std::map<std::vector<int64_t>, std::unique_ptr<Plan>> plans_;
    Plan* last_ = nullptr;
};

}  // namespace lsf::kernels
#endif
