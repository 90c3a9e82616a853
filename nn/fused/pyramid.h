// The block + deblock pyramid of OpenPCDet's BaseBEVBackbone over nn modules: level i runs
// blocks[i] on the previous level's block output (level 0: x) and deblocks[i] on its own block
// output; the deblock outputs are concatenated on channels. In eval mode with no gradient to record,
// each [ZeroPad2d] Conv2d / ConvTranspose2d + BatchNorm + [ReLU] group is folded into one convolution
// (w' = w * gamma / sqrt(var + eps) per output channel, b' = beta + (b - mean) * gamma / sqrt(var + eps))
// and the whole pyramid runs as one oneDNN chain with blocked activations
// (lib/kernels/conv2d_chain_onednn.h): the same function as the modules up to f32 rounding
// (tests/nn/test_fused.cpp), no gradient recorded. Otherwise each level is FusedSequential::forward.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "lib/core/tensor.h"
#include "nn/fused/fused_sequential.h"
#include "nn/precision.h"

namespace lsf::nn {

struct PyramidOutput {
    Tensor out;                         // (B, sum of the deblocks' channels, Ho, Wo)
    std::vector<Tensor> block_outputs;  // per level (B, C_i, H_i, W_i)
};

// x (B, C, H, W). fused_inference = false: never the eval chain. `label` names the pyramid in
// messages ("BaseBEVBackbone"); a fallback from the eval chain is reported and counted
// (fused_sequential.h) like the training chain's. precision = bf16: the eval chain runs in bf16
// (conv2d_chain_onednn.h; outputs f32); it has no layer-by-layer fallback, so when the chain cannot
// run in eval mode without autograd it is an error; in training mode or when a gradient is
// recorded the f32 path runs (bf16 is inference-only). precision = int8 (int8 must be calibrated)
// or int8 calibrating: see Int8Pyramid below; no fallback either.
class Int8Pyramid;
PyramidOutput forward_pyramid(const ModuleList<FusedSequential>& blocks, const ModuleList<FusedSequential>& deblocks,
                              const Tensor& x, bool fused_inference, const std::string& label,
                              Precision precision = Precision::f32, Int8Pyramid* int8 = nullptr);

// int8 inference (docs/performance.md, "int8 inference"; lib/kernels/conv2d_chain_int8.h). The
// calibration: the activation ranges the f32 eval chain computes over the calibration frames,
// merged by max (exact, so independent of the order of the frames and of the thread count).
struct Int8Calibration {
    std::vector<float> act_max;  // the chain input, then every block conv's output, in chain order
    float input_min = 0.f;       // the smallest chain input seen (u8 needs >= 0)
    int frames = 0;              // forwards merged (0: not calibrated)
};

// The int8 state of one pyramid, handed to forward_pyramid. While calibrating, eval forwards run
// the f32 chain and merge its ranges; with precision int8, eval forwards run the quantised chain:
// the modules' weights folded and quantised at the first int8 forward after set_calibration (taken
// once: set the calibration again after changing the weights). Not thread-safe while calibrating.
class Int8Pyramid {
public:
    Int8Pyramid();
    ~Int8Pyramid();
    void begin_calibration();  // clears the ranges
    void end_calibration();
    bool calibrating() const { return calibrating_; }
    const Int8Calibration& calibration() const { return cal_; }
    // Checks the ranges (u8 input >= 0) and drops the quantised chain; errors name `label`.
    void set_calibration(const Int8Calibration& c, const std::string& label);
    // The oneDNN implementation of every int8 convolution of the last run ("brgconv:avx512_core_vnni", ...).
    std::vector<std::string> implementations() const;
    // forward_pyramid's two int8 branches: "" or why the chain cannot run.
    std::string calibrate(const ModuleList<FusedSequential>& blocks, const ModuleList<FusedSequential>& deblocks,
                          const Tensor& x, PyramidOutput* out);
    std::string run(const ModuleList<FusedSequential>& blocks, const ModuleList<FusedSequential>& deblocks,
                    const Tensor& x, PyramidOutput* out);
    // The same quantised chain through the plain reference (kernels::int8_chain_forward_ref): the
    // tests' oracle, slow. Quantises as run does when run has not yet.
    std::string run_reference(const ModuleList<FusedSequential>& blocks, const ModuleList<FusedSequential>& deblocks,
                              const Tensor& x, PyramidOutput* out);

    struct Chain;  // the quantised chain (pyramid.cpp)

private:
    bool calibrating_ = false;
    Int8Calibration cal_;
    std::unique_ptr<Chain> chain_;
};

}  // namespace lsf::nn
