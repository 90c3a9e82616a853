// block_forward_fused_train: see bev_fused_train.h.
#include "detectors/backbones_2d/bev_fused_train.h"

#include "detectors/model_utils/fused_sequential.h"
#include "lib/autograd/autograd.h"
#include "lib/kernels/conv_bn_relu_train_onednn.h"
#include "nn/layers.h"

namespace lsf::det {

#ifdef LSF_WITH_ONEDNN
namespace {

struct Parsed {
    std::vector<kernels::ConvBnLayer> layers;
    std::vector<nn::BatchNorm*> bns;
    std::vector<Tensor> params;  // w, gamma, beta per layer
};

// seq as groups of [ZeroPad2d] Conv2d (no bias) BatchNorm2d (training) ReLU; false otherwise.
bool parse_block(nn::Sequential& seq, Parsed* out) {
    std::vector<ConvBnGroup> groups;
    if (!conv_bn_groups(seq, &groups) || groups.empty()) return false;
    for (const ConvBnGroup& g : groups) {
        nn::Conv2d* conv = g.conv;
        auto* bn = dynamic_cast<nn::BatchNorm2d*>(g.bn);
        if (!conv || !bn || !g.relu || conv->bias.defined() || !bn->is_training()) return false;
        if (conv->weight.dtype() != DType::f32 || bn->weight.dtype() != DType::f32 || conv->kernel_size < 1) return false;
        kernels::ConvBnLayer l;
        l.ci = conv->in_channels, l.co = conv->out_channels;
        l.k = conv->kernel_size, l.stride = conv->stride, l.pad = g.pad + conv->padding;
        l.eps = bn->eps;
        l.w = conv->weight.data<float>(), l.gamma = bn->weight.data<float>(), l.beta = bn->bias.data<float>();
        out->layers.push_back(l);
        out->bns.push_back(bn);
        out->params.insert(out->params.end(), {conv->weight, bn->weight, bn->bias});
    }
    return true;
}

// BatchNorm::forward's side effects: running estimates moved by momentum (unbiased variance of the
// M = B H W values per channel) and the batch counter.
void update_running_stats(nn::BatchNorm& bn, const std::vector<double>& mean, const std::vector<double>& var,
                          int64_t M) {
    float* rm = bn.running_mean.data<float>();
    float* rv = bn.running_var.data<float>();
    const double m = bn.momentum, unbias = double(M) / double(M - 1);
    for (size_t c = 0; c < mean.size(); ++c) {
        rm[c] = float((1 - m) * rm[c] + m * mean[c]);
        rv[c] = float((1 - m) * rv[c] + m * var[c] * unbias);
    }
    bn.num_batches_tracked.data<int64_t>()[0] += 1;
}

}  // namespace
#endif

bool block_forward_fused_train(nn::Sequential& seq, const Tensor& x, Tensor* y) {
#ifdef LSF_WITH_ONEDNN
    Parsed p;
    if (x.dtype() != DType::f32 || x.dim() != 4 || !parse_block(seq, &p)) return false;
    const int64_t B = x.size(0);
    LSF_CHECK(x.size(1) == p.layers[0].ci, "Conv2d(%lld): expected (B, %lld, H, W), got %s",
              (long long)p.layers[0].ci, (long long)p.layers[0].ci, x.str().c_str());
    kernels::ConvBnChainForward r;
    if (!kernels::conv_bn_relu_chain_forward_train(B, x.size(1), x.size(2), x.size(3), x.data<float>(), p.layers, &r))
        return false;
    int64_t h = x.size(2), w = x.size(3);
    for (size_t l = 0; l < p.layers.size(); ++l) {
        const kernels::ConvBnLayer& c = p.layers[l];
        h = (h + 2 * c.pad - c.k) / c.stride + 1, w = (w + 2 * c.pad - c.k) / c.stride + 1;
        LSF_CHECK(B * h * w > 1, "batch_norm: training needs more than one value per channel, got (%lld, %lld, %lld, %lld)",
                  (long long)B, (long long)c.co, (long long)h, (long long)w);
        update_running_stats(*p.bns[l], r.mean[l], r.var[l], B * h * w);
    }
    *y = Tensor::from_storage(std::move(r.y), {B, p.layers.back().co, r.Ho, r.Wo});
    std::vector<Tensor> inputs{x};
    inputs.insert(inputs.end(), p.params.begin(), p.params.end());
    bool any = false;
    for (const Tensor& t : inputs) any = any || needs_grad(t);
    if (!any) return true;
    std::vector<Tensor> params;
    for (const Tensor& t : p.params) params.push_back(t.detach());
    record(*y, Op::conv_bn_relu_chain, inputs,
           [saved = r.saved, layers = p.layers, params, xs = x.shape(), gx = x.requires_grad()](const Tensor& g) -> Grads {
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
    return true;
#else
    (void)seq, (void)x, (void)y;
    return false;
#endif
}

}  // namespace lsf::det
