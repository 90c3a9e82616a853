// bev_forward_fused_inference: see bev_fused_inference.h.
#include "detectors/backbones_2d/bev_fused_inference.h"

#include <cmath>

#include "detectors/model_utils/fused_sequential.h"
#include "lib/kernels/conv2d_chain_onednn.h"
#include "nn/layers.h"

namespace lsf::det {
namespace {

#ifdef LSF_WITH_ONEDNN
struct FoldedConv {
    kernels::ChainConv c;
    Tensor scale, b;  // (co): weight scale and bias of the folded BN (the chain scales the weights)
};

// Folds `seq` = groups of [ZeroPad2d] (Conv2d | ConvTranspose2d) BatchNorm (eval) [ReLU]; false otherwise.
bool fold_sequential(nn::Sequential& seq, std::vector<FoldedConv>* out) {
    std::vector<ConvBnGroup> groups;
    if (!conv_bn_groups(seq, &groups)) return false;
    for (const ConvBnGroup& grp : groups) {
        nn::Conv2d* conv = grp.conv;
        nn::ConvTranspose2d* convt = grp.deconv;
        nn::BatchNorm* bn = grp.bn;
        if (bn->is_training()) return false;
        if (convt && (grp.pad != 0 || convt->padding != 0)) return false;  // a ZeroPad2d cannot precede a deconv here
        const Tensor& w = conv ? conv->weight : convt->weight;
        const Tensor& cb = conv ? conv->bias : convt->bias;
        if (w.dtype() != DType::f32 || bn->weight.dtype() != DType::f32) return false;
        FoldedConv f;
        f.c.transposed = convt != nullptr;
        f.c.ci = conv ? w.size(1) : w.size(0);
        f.c.co = conv ? w.size(0) : w.size(1);
        f.c.k = int(w.size(2));
        f.c.stride = conv ? conv->stride : convt->stride;
        f.c.pad = grp.pad + (conv ? conv->padding : 0);
        f.c.relu = grp.relu;
        const int64_t co = f.c.co;
        f.scale = Tensor::empty({co}, DType::f32);
        f.b = Tensor::empty({co}, DType::f32);
        const float *g = bn->weight.data<float>(), *be = bn->bias.data<float>();
        const float *rm = bn->running_mean.data<float>(), *rv = bn->running_var.data<float>();
        for (int64_t o = 0; o < co; ++o) {
            const double sc = double(g[o]) / std::sqrt(double(rv[o]) + bn->eps);
            const double b0 = cb.defined() ? double(cb.data<float>()[o]) : 0.0;
            f.scale.data<float>()[o] = float(sc);
            f.b.data<float>()[o] = float(double(be[o]) + (b0 - double(rm[o])) * sc);
        }
        f.c.w = w.data<float>();
        f.c.w_scale = f.scale.data<float>();
        f.c.b = f.b.data<float>();
        out->push_back(std::move(f));
    }
    return true;
}
#endif

}  // namespace

bool bev_forward_fused_inference(nn::ModuleList<nn::Sequential>& blocks, nn::ModuleList<nn::Sequential>& deblocks,
                                 const Tensor& x, Backbone2dOutput* out) {
#ifdef LSF_WITH_ONEDNN
    if (x.dtype() != DType::f32 || x.dim() != 4 || blocks.size() == 0 || blocks.size() != deblocks.size())
        return false;
    std::vector<std::vector<FoldedConv>> folded(blocks.size()), up(blocks.size());  // own the scales / biases
    std::vector<kernels::ChainLevel> levels(blocks.size());
    std::vector<Shape> block_shapes;
    const int64_t B = x.size(0);
    int64_t h = x.size(2), w = x.size(3), c_total = 0, Ho = 0, Wo = 0;
    for (size_t i = 0; i < blocks.size(); ++i) {
        if (!fold_sequential(blocks[i], &folded[i]) || !fold_sequential(deblocks[i], &up[i]) || folded[i].empty() ||
            up[i].size() != 1 || !up[i][0].c.transposed)
            return false;
        for (const FoldedConv& f : folded[i]) {
            levels[i].block.push_back(f.c);
            h = (h + 2 * f.c.pad - f.c.k) / f.c.stride + 1, w = (w + 2 * f.c.pad - f.c.k) / f.c.stride + 1;
        }
        if (h < 1 || w < 1) return false;
        block_shapes.push_back({B, folded[i].back().c.co, h, w});
        const kernels::ChainConv& d = up[i][0].c;
        levels[i].deblock = d;
        levels[i].out_c0 = c_total;
        c_total += d.co;
        const int64_t uh = (h - 1) * d.stride + d.k, uw = (w - 1) * d.stride + d.k;
        if (i == 0) Ho = uh, Wo = uw;
        if (uh != Ho || uw != Wo) return false;  // the unfused path reports the mismatch
    }
    kernels::ChainOutput r;
    if (!kernels::conv_chain_forward_onednn(B, x.size(1), x.size(2), x.size(3), x.data<float>(), levels, c_total, Ho,
                                            Wo, &r))
        return false;
    out->spatial_features_2d = Tensor::from_storage(std::move(r.out), {B, c_total, Ho, Wo});
    out->block_outputs.clear();
    for (size_t i = 0; i < block_shapes.size(); ++i)
        out->block_outputs.push_back(Tensor::from_storage(std::move(r.block_out[i]), block_shapes[i]));
    return true;
#else
    (void)blocks, (void)deblocks, (void)x, (void)out;
    return false;
#endif
}

}  // namespace lsf::det
