// Inference-only chains of 2-D convolutions through oneDNN with the activations kept in oneDNN's
// blocked layout (nChw16c) from layer to layer: the NCHW input is reordered once, each level's block
// output once, and its up-sampling (transposed conv, k = stride) once, into a channel slice of the
// NCHW output. Every layer is conv + per-channel bias + optional ReLU with eval-mode
// BatchNorm folded in: a per-output-channel weight scale, applied layer by layer as the weights are
// reordered (no copy of all weights), and a bias.
// This is OpenPCDet BaseBEVBackbone's blocks + deblocks in eval mode (detectors/backbones_2d/);
// tested against the unfused autograd ops (tests/nn/test_fused.cpp).
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#ifdef LSF_WITH_ONEDNN
namespace lsf::kernels {

struct ChainConv {
    bool transposed = false;  // ConvTranspose2d, weight (ci, co, k, k); else Conv2d, weight (co, ci, k, k)
    int64_t ci = 0, co = 0;
    int k = 1, stride = 1, pad = 0;
    const float* w = nullptr;        // PyTorch layout (above)
    const float* w_scale = nullptr;  // (co): the weights used are w * w_scale[output channel]; null = 1
    const float* b = nullptr;        // (co)
    bool relu = true;
};

struct ChainLevel {
    std::vector<ChainConv> block;  // Conv2d layers, applied in order to the previous block output (level 0: x)
    ChainConv deblock;             // transposed, k = stride, pad 0: block output -> out channels [out_c0, out_c0 + co)
    int64_t out_c0 = 0;
};

struct ChainOutput {  // buffers from the caching allocator (lib/core/allocator.h), NCHW f32
    std::shared_ptr<uint8_t> out;                     // (B, Ctot, Ho, Wo)
    std::vector<std::shared_ptr<uint8_t>> block_out;  // per level, the block output (B, co, h, w)
};

// x (B, C, H, W) NCHW -> result->out (B, Ctot, Ho, Wo) NCHW, every level's deblock writing its
// slice (they must tile [0, Ctot)). A deblock (a k = stride transposed conv: one k x k patch per
// input pixel) runs as 1x1 convs with k k channels per output channel on the blocked block output,
// in groups of <= 256 conv channels, each result copied into place in the NCHW output.
// Intermediates and the scratchpad are released as soon as the next layer has consumed them, and
// the output is allocated only when the first deblock needs it (lower peak memory). Returns false
// when oneDNN has no primitive for a layer, a deblock is not of that form or not Ho x Wo.
// bf16 = true: the inference-only bf16 chain (docs/performance.md): x, the folded weights and every
// activation between layers in bf16 (round to nearest even, by oneDNN's reorders), f32 biases and
// f32 accumulation inside the convolutions; the block outputs and the deblocks' results (the 1x1
// convs' destinations) are f32, so `result` is f32 as in the f32 chain.
// stats (f32 chain only; the int8 calibration, conv2d_chain_int8.h): the ranges of the chain's
// activations as the f32 chain computes them: input_min, and act_max = {max |x|, then the max |.|
// of every block conv's output in chain order} (post-ReLU outputs are >= 0).
struct ChainStats {
    float input_min = 0.f;
    std::vector<float> act_max;
};
bool conv_chain_forward_onednn(int64_t B, int64_t C, int64_t H, int64_t W, const float* x,
                               const std::vector<ChainLevel>& levels, int64_t Ctot, int64_t Ho, int64_t Wo,
                               ChainOutput* result, bool bf16 = false, ChainStats* stats = nullptr);

// Shared with the int8 chain (conv2d_chain_int8.h). A transposed conv with k = stride and no padding
// is, for output channels [o0, o0 + g), a 1x1 conv with g k k channels: its weights wc (g k k, ci)
// (BN scale folded) and bias bc (g k k).
void deblock_group_weights(const ChainConv& d, int64_t o0, int64_t g, float* wc, float* bc);
// The deblock's group size g for a (B, ., h, w) block output (0: no size fits whole 16-channel blocks).
int64_t deblock_group_size(const ChainConv& d, int64_t B, int64_t h, int64_t w);
// A 1x1 conv result R (B, gkk / cbs, h w, cbs) -> the k x k patches of output channels [0, g) of y
// (batch stride y_bs).
void scatter_patches(const float* R, int64_t B, int64_t gkk, int64_t cbs, int64_t h, int64_t w, int k, float* y,
                     int64_t y_bs);
// Number of chain plans created so far (tests check that the fused path ran and reuses its plan).
int conv_chain_onednn_plan_count();

}  // namespace lsf::kernels
#endif
