// FusedSequential, conv_bn_groups and the path counters: see fused_sequential.h.
#include "nn/fused/fused_sequential.h"

#include <atomic>
#include <cstdio>
#include <mutex>
#include <set>

#include "lib/ops/ops.h"
#include "nn/fused/train_chain.h"

namespace lsf::nn {
namespace {

std::atomic<int64_t> g_inference{0}, g_training{0}, g_fallback{0}, g_training_bf16{0}, g_bf16_fallback{0};

// A training-chain candidate: [ZeroPad2d] Conv2d BatchNorm2d groups only (what the chain is for;
// whether it can run is forward_train_chain's answer). Deconvolutions and other layers are not.
bool is_conv_bn_stack(const std::vector<ConvBnGroup>& groups) {
    if (groups.empty()) return false;
    for (const ConvBnGroup& g : groups)
        if (!g.conv || !dynamic_cast<BatchNorm2d*>(g.bn)) return false;
    return true;
}

}  // namespace

FusedPathStats fused_path_stats() {
    FusedPathStats s;
    s.fused_inference = g_inference.load(), s.fused_training = g_training.load(), s.fallback = g_fallback.load();
    s.fused_training_bf16 = g_training_bf16.load(), s.bf16_fallback = g_bf16_fallback.load();
    return s;
}

void reset_fused_path_stats() {
    g_inference = 0, g_training = 0, g_fallback = 0, g_training_bf16 = 0, g_bf16_fallback = 0;
}

void count_fused_inference() { ++g_inference; }

namespace {
// "lsf: LABEL: WHAT not used: REASON; INSTEAD" to stderr, the first time this (label, what, reason)
// is seen in the process.
void warn_once(const std::string& label, const std::string& what, const std::string& reason, const char* instead) {
    static std::mutex mu;
    static auto* seen = new std::set<std::string>();  // never destroyed (static order)
    const std::string key = label + '\n' + what + '\n' + reason;
    {
        std::lock_guard<std::mutex> lock(mu);
        if (!seen->insert(key).second) return;
    }
    std::fprintf(stderr, "lsf: %s: %s not used: %s; %s\n", label.c_str(), what.c_str(), reason.c_str(), instead);
}
}  // namespace

void report_fallback(const std::string& label, const char* path, const std::string& reason) {
    ++g_fallback;
    warn_once(label, std::string("fused ") + path + " path", reason, "running layer by layer");
}

bool conv_bn_groups(const Sequential& seq, std::vector<ConvBnGroup>* out) {
    int pad = 0;
    for (size_t i = 0; i < seq.size(); ++i) {
        if (auto* zp = dynamic_cast<ZeroPad2d*>(&seq[i])) {
            pad += zp->padding;
            continue;
        }
        ConvBnGroup g;
        g.conv = dynamic_cast<Conv2d*>(&seq[i]);
        g.deconv = dynamic_cast<ConvTranspose2d*>(&seq[i]);
        g.bn = i + 1 < seq.size() ? dynamic_cast<BatchNorm*>(&seq[i + 1]) : nullptr;
        if ((!g.conv && !g.deconv) || !g.bn) return false;
        g.relu = i + 2 < seq.size() && dynamic_cast<ReLU*>(&seq[i + 2]) != nullptr;
        g.pad = pad;
        g.index = i;
        pad = 0;
        i += g.relu ? 2 : 1;  // past the BN (and the ReLU)
        out->push_back(g);
    }
    return pad == 0;
}

Tensor FusedSequential::forward(const Tensor& x) {
    if (fused_training_ && is_training()) {
        std::vector<ConvBnGroup> groups;
        if (conv_bn_groups(*this, &groups) && is_conv_bn_stack(groups)) {
            Tensor y;
            std::string bf16_why;
            const std::string why = forward_train_chain(groups, x, &y, train_precision_, &bf16_why);
            if (why.empty()) {
                ++g_training;
                if (train_precision_ == Precision::bf16 && bf16_why.empty()) ++g_training_bf16;
                if (!bf16_why.empty()) {
                    ++g_bf16_fallback;
                    warn_once(label_, "bf16 training chain", bf16_why, "running the f32 chain");
                }
                return y;
            }
            report_fallback(label_, "training", why);
        }
    }
    return forward_layers(x);
}

Tensor FusedSequential::forward_layers(const Tensor& x_in) {
    Tensor x = x_in;
    const size_t n = size();
    for (size_t i = 0; i < n; ++i) {
        Layer& layer = (*this)[i];
        Layer* next = i + 1 < n ? &(*this)[i + 1] : nullptr;
        auto* pad = dynamic_cast<ZeroPad2d*>(&layer);
        auto* conv = dynamic_cast<Conv2d*>(next);
        if (pad && conv && conv->padding == 0) {
            LSF_CHECK(x.dim() == 4 && x.size(1) == conv->in_channels, "Conv2d(%lld): expected (B, %lld, H, W), got %s",
                      (long long)conv->in_channels, (long long)conv->in_channels, x.str().c_str());
            x = conv2d(x, conv->weight, conv->bias, conv->stride, pad->padding);
            ++i;
            continue;
        }
        auto* bn = dynamic_cast<BatchNorm*>(&layer);
        if (bn && dynamic_cast<ReLU*>(next)) {
            x = bn->forward_relu(x);
            ++i;
            continue;
        }
        x = layer.forward(x);
    }
    return x;
}

}  // namespace lsf::nn
