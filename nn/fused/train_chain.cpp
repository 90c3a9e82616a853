// forward_train_chain: see train_chain.h.
#include "nn/fused/train_chain.h"

#include "lib/autograd/autograd.h"
#include "lib/kernels/conv_bn_relu_train_onednn.h"

namespace lsf::nn {

#ifdef LSF_WITH_ONEDNN
namespace {

struct Parsed {
    std::vector<kernels::ConvBnLayer> layers;
    std::vector<BatchNorm*> bns;
    std::vector<Tensor> params;  // w, gamma, beta per layer
};

std::string layer_name(const ConvBnGroup& g) {
    return "layer " + std::to_string(g.index) + " (Conv2d " + std::to_string(g.conv->in_channels) + " -> " +
           std::to_string(g.conv->out_channels) + ")";
}

// The kernel's layers, or why the groups do not fit it ("" = they do).
std::string parse_groups(const std::vector<ConvBnGroup>& groups, Parsed* out) {
    for (const ConvBnGroup& g : groups) {
        Conv2d* conv = g.conv;
        BatchNorm* bn = g.bn;
        if (conv->weight.dtype() != DType::f32 || bn->weight.dtype() != DType::f32)
            return layer_name(g) + " has " + dtype_name(conv->weight.dtype()) + " parameters (the chain is f32 only)";
        if (conv->bias.defined()) return layer_name(g) + " has a bias";
        if (!g.relu) return layer_name(g) + " is not followed by BatchNorm2d + ReLU";
        if (!bn->is_training()) return "the BatchNorm2d after " + layer_name(g) + " is in eval mode";
        if (conv->out_channels % 16 != 0)
            return layer_name(g) + ": output channels not a multiple of 16 (the chain's blocked layout)";
        kernels::ConvBnLayer l;
        l.ci = conv->in_channels, l.co = conv->out_channels;
        l.k = conv->kernel_size, l.stride = conv->stride, l.pad = g.pad + conv->padding;
        l.eps = bn->eps;
        l.w = conv->weight.data<float>(), l.gamma = bn->weight.data<float>(), l.beta = bn->bias.data<float>();
        out->layers.push_back(l);
        out->bns.push_back(bn);
        out->params.insert(out->params.end(), {conv->weight, bn->weight, bn->bias});
    }
    return "";
}

// The one backward node of the chain: d x and d (w, gamma, beta) of every layer.
void record_chain(Tensor& y, const Tensor& x, const Parsed& p, std::shared_ptr<kernels::ConvBnChainSaved> saved) {
    std::vector<Tensor> inputs{x};
    inputs.insert(inputs.end(), p.params.begin(), p.params.end());
    bool any = false;
    for (const Tensor& t : inputs) any = any || needs_grad(t);
    if (!any) return;
    std::vector<Tensor> params;
    for (const Tensor& t : p.params) params.push_back(t.detach());
    record(y, Op::conv_bn_relu_chain, inputs,
           [saved, layers = p.layers, params, xs = x.shape(), gx = x.requires_grad()](const Tensor& g) -> Grads {
               Grads out;
               out.push_back(gx ? Tensor::empty(xs, DType::f32) : Tensor());
               std::vector<float*> dw, dgamma, dbeta;
               for (size_t l = 0; l < layers.size(); ++l) {
                   std::vector<float*>* dst[3] = {&dw, &dgamma, &dbeta};
                   for (int k = 0; k < 3; ++k) {
                       out.push_back(Tensor::empty(params[3 * l + size_t(k)].shape(), DType::f32));
                       dst[k]->push_back(out.back().data<float>());
                   }
               }
               kernels::conv_bn_relu_chain_backward_train(*saved, layers, g.data<float>(),
                                                          gx ? out[0].data<float>() : nullptr, dw, dgamma, dbeta);
               return out;
           });
}

}  // namespace

std::string forward_train_chain(const std::vector<ConvBnGroup>& groups, const Tensor& x, Tensor* y,
                                Precision precision, std::string* bf16_fallback) {
    if (x.dtype() != DType::f32 || x.dim() != 4) return "input " + x.str() + " is not (B, C, H, W) f32";
    Parsed p;
    const std::string why = parse_groups(groups, &p);
    if (!why.empty()) return why;
    const int64_t B = x.size(0);
    LSF_CHECK(x.size(1) == p.layers[0].ci, "Conv2d(%lld): expected (B, %lld, H, W), got %s",
              (long long)p.layers[0].ci, (long long)p.layers[0].ci, x.str().c_str());
    kernels::ConvBnChainForward r;
    bool ran = false;
    if (precision == Precision::bf16) {
        ran = kernels::conv_bn_relu_chain_forward_train(B, x.size(1), x.size(2), x.size(3), x.data<float>(), p.layers,
                                                        &r, true);
        if (!ran && bf16_fallback) *bf16_fallback = "oneDNN has no native bf16 primitive for input " + x.str();
    }
    if (!ran &&
        !kernels::conv_bn_relu_chain_forward_train(B, x.size(1), x.size(2), x.size(3), x.data<float>(), p.layers, &r))
        return "oneDNN has no primitive for input " + x.str();
    int64_t h = x.size(2), w = x.size(3);
    for (size_t l = 0; l < p.layers.size(); ++l) {
        const kernels::ConvBnLayer& c = p.layers[l];
        h = (h + 2 * c.pad - c.k) / c.stride + 1, w = (w + 2 * c.pad - c.k) / c.stride + 1;
        LSF_CHECK(B * h * w > 1,
                  "batch_norm: training needs more than one value per channel, got (%lld, %lld, %lld, %lld)",
                  (long long)B, (long long)c.co, (long long)h, (long long)w);
        p.bns[l]->track_batch(r.mean[l], r.var[l], B * h * w);
    }
    *y = Tensor::from_storage(std::move(r.y), {B, p.layers.back().co, r.Ho, r.Wo});
    record_chain(*y, x, p, r.saved);
    return "";
}

#else

std::string forward_train_chain(const std::vector<ConvBnGroup>&, const Tensor&, Tensor*, Precision, std::string*) {
    return "built without oneDNN";
}

#endif

}  // namespace lsf::nn
