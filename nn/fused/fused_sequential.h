// FusedSequential: an nn::Sequential (same children, same state_dict names) whose forward takes the
// fast paths for OpenPCDet's [ZeroPad2d] Conv2d BatchNorm [ReLU] groups. Always, and exactly:
// ZeroPad2d(p) + Conv2d(padding 0) runs as one conv2d with padding p, BatchNorm + ReLU as one
// batch_norm_relu pass. In training mode, when every group is [ZeroPad2d] Conv2d (no bias)
// BatchNorm2d ReLU, the whole sequence runs as one autograd op whose activations stay in oneDNN's
// blocked layout (train_chain.h; OpenPCDet BaseBEVBackbone's blocks). The eval-mode chain of a
// block + deblock pyramid is nn/fused/pyramid.h. When a fused path cannot run, the forward says
// why once on stderr and runs layer by layer; FusedPathStats counts which path ran.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "lib/core/tensor.h"
#include "nn/layers.h"
#include "nn/module.h"
#include "nn/precision.h"

namespace lsf::nn {

// How often each path ran since the start (or reset_fused_path_stats), process-wide: a fused
// inference chain (one whole pyramid forward), a fused training chain (one FusedSequential forward),
// or a fallback (a fused path applied to the mode and was enabled but could not run: layer by layer).
// Of the training chains, fused_training_bf16 ran in bf16 and bf16_fallback were asked for bf16 but
// ran the f32 chain (no oneDNN bf16 primitive for the shapes; said once per block and reason).
struct FusedPathStats {
    int64_t fused_inference = 0, fused_training = 0, fallback = 0;
    int64_t fused_training_bf16 = 0, bf16_fallback = 0;
};
FusedPathStats fused_path_stats();
void reset_fused_path_stats();

// One [ZeroPad2d] (Conv2d | ConvTranspose2d) BatchNorm [ReLU] group of a Sequential: the unit the
// fused paths turn into one convolution.
struct ConvBnGroup {
    Conv2d* conv = nullptr;  // exactly one of conv / deconv is set
    ConvTranspose2d* deconv = nullptr;
    BatchNorm* bn = nullptr;
    bool relu = false;
    int pad = 0;       // the ZeroPad2d padding before the conv (not counting the conv's own)
    size_t index = 0;  // the conv's index in the Sequential (for messages)
};
// seq as such groups, in order; false when a layer falls outside them or padding ends the sequence.
bool conv_bn_groups(const Sequential& seq, std::vector<ConvBnGroup>* out);

class FusedSequential : public Sequential {
public:
    // `label` names the sequence in the fallback message ("BaseBEVBackbone.blocks.1").
    explicit FusedSequential(std::string label = "Sequential") : label_(std::move(label)) {}
    Tensor forward(const Tensor& x) override;
    const std::string& label() const { return label_; }
    // false: never the training chain (the layer-by-layer path, for tests and comparisons).
    void set_fused_training(bool on) { fused_training_ = on; }
    bool fused_training() const { return fused_training_; }
    // bf16: the training chain in bf16 mixed precision (train_chain.h; f32 weights and gradients).
    void set_train_precision(Precision p) { train_precision_ = p; }
    Precision train_precision() const { return train_precision_; }
    // The layers one by one with the two exact fusions (what forward falls back to).
    Tensor forward_layers(const Tensor& x);

private:
    std::string label_;
    bool fused_training_ = true;
    Precision train_precision_ = Precision::f32;
};

// Counts one fallback and, the first time this (label, reason) pair is seen in the process, writes
// "lsf: <label>: fused <path> path not used: <reason>; running layer by layer" to stderr.
void report_fallback(const std::string& label, const char* path, const std::string& reason);
void count_fused_inference();

}  // namespace lsf::nn
