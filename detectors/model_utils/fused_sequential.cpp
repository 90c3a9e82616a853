// forward_fused: see fused_sequential.h.
#include "detectors/model_utils/fused_sequential.h"

#include "lib/ops/ops.h"
#include "nn/layers.h"

namespace lsf::det {

Tensor forward_fused(nn::Sequential& seq, Tensor x) {
    const size_t n = seq.size();
    for (size_t i = 0; i < n; ++i) {
        nn::Layer& layer = seq[i];
        nn::Layer* next = i + 1 < n ? &seq[i + 1] : nullptr;
        auto* pad = dynamic_cast<nn::ZeroPad2d*>(&layer);
        auto* conv = dynamic_cast<nn::Conv2d*>(next);
        if (pad && conv && conv->padding == 0) {
            LSF_CHECK(x.dim() == 4 && x.size(1) == conv->in_channels, "Conv2d(%lld): expected (B, %lld, H, W), got %s",
                      (long long)conv->in_channels, (long long)conv->in_channels, x.str().c_str());
            x = conv2d(x, conv->weight, conv->bias, conv->stride, pad->padding);
            ++i;
            continue;
        }
        auto* bn = dynamic_cast<nn::BatchNorm*>(&layer);
        if (bn && dynamic_cast<nn::ReLU*>(next)) {
            LSF_CHECK(x.dim() >= 2 && x.size(1) == bn->num_features, "BatchNorm(%lld): got %s",
                      (long long)bn->num_features, x.str().c_str());
            x = batch_norm_relu(x, bn->weight, bn->bias, bn->running_mean, bn->running_var, bn->is_training(),
                                bn->momentum, bn->eps);
            if (bn->is_training()) bn->num_batches_tracked.data<int64_t>()[0] += 1;
            ++i;
            continue;
        }
        x = layer.forward(x);
    }
    return x;
}

bool conv_bn_groups(nn::Sequential& seq, std::vector<ConvBnGroup>* out) {
    int pad = 0;
    for (size_t i = 0; i < seq.size(); ++i) {
        if (auto* zp = dynamic_cast<nn::ZeroPad2d*>(&seq[i])) {
            pad += zp->padding;
            continue;
        }
        ConvBnGroup g;
        g.conv = dynamic_cast<nn::Conv2d*>(&seq[i]);
        g.deconv = dynamic_cast<nn::ConvTranspose2d*>(&seq[i]);
        g.bn = i + 1 < seq.size() ? dynamic_cast<nn::BatchNorm*>(&seq[i + 1]) : nullptr;
        if ((!g.conv && !g.deconv) || !g.bn) return false;
        g.relu = i + 2 < seq.size() && dynamic_cast<nn::ReLU*>(&seq[i + 2]) != nullptr;
        g.pad = pad;
        pad = 0;
        i += g.relu ? 2 : 1;  // past the BN (and the ReLU)
        out->push_back(g);
    }
    return pad == 0;
}

}  // namespace lsf::det
