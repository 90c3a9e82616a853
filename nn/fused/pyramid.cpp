// forward_pyramid: see pyramid.h (the eval chain folds BN exactly as the unfused modules compute it).
#include "nn/fused/pyramid.h"

#include <cmath>

#include "lib/autograd/autograd.h"
#include "lib/kernels/conv2d_chain_onednn.h"
#include "lib/ops/ops.h"

namespace lsf::nn {
namespace {

#ifdef LSF_WITH_ONEDNN
struct FoldedConv {
    kernels::ChainConv c;
    Tensor scale, b;  // (co): weight scale and bias of the folded BN (the chain scales the weights)
};

// The folded convolution of one group (BN in eval mode), or why it cannot be folded ("" = folded).
std::string fold_group(const ConvBnGroup& grp, FoldedConv* f) {
    Conv2d* conv = grp.conv;
    ConvTranspose2d* convt = grp.deconv;
    BatchNorm* bn = grp.bn;
    const std::string where = "layer " + std::to_string(grp.index) + (conv ? " (Conv2d)" : " (ConvTranspose2d)");
    if (bn->is_training()) return "the BatchNorm after " + where + " is in training mode";
    if (convt && (grp.pad != 0 || convt->padding != 0)) return where + " is a padded deconvolution";
    const Tensor& w = conv ? conv->weight : convt->weight;
    const Tensor& cb = conv ? conv->bias : convt->bias;
    if (w.dtype() != DType::f32 || bn->weight.dtype() != DType::f32)
        return where + " has " + dtype_name(w.dtype()) + " parameters (the chain is f32 only)";
    f->c.transposed = convt != nullptr;
    f->c.ci = conv ? w.size(1) : w.size(0);
    f->c.co = conv ? w.size(0) : w.size(1);
    f->c.k = int(w.size(2));
    f->c.stride = conv ? conv->stride : convt->stride;
    f->c.pad = grp.pad + (conv ? conv->padding : 0);
    f->c.relu = grp.relu;
    const int64_t co = f->c.co;
    f->scale = Tensor::empty({co}, DType::f32);
    f->b = Tensor::empty({co}, DType::f32);
    const float *g = bn->weight.data<float>(), *be = bn->bias.data<float>();
    const float *rm = bn->running_mean.data<float>(), *rv = bn->running_var.data<float>();
    for (int64_t o = 0; o < co; ++o) {
        const double sc = double(g[o]) / std::sqrt(double(rv[o]) + bn->eps);
        const double b0 = cb.defined() ? double(cb.data<float>()[o]) : 0.0;
        f->scale.data<float>()[o] = float(sc);
        f->b.data<float>()[o] = float(double(be[o]) + (b0 - double(rm[o])) * sc);
    }
    f->c.w = w.data<float>();
    f->c.w_scale = f->scale.data<float>();
    f->c.b = f->b.data<float>();
    return "";
}

// Every group of seq folded, or why not.
std::string fold_sequential(const FusedSequential& seq, std::vector<FoldedConv>* out) {
    std::vector<ConvBnGroup> groups;
    if (!conv_bn_groups(seq, &groups) || groups.empty())
        return seq.label() + " is not [ZeroPad2d] conv BN [ReLU] groups";
    for (const ConvBnGroup& grp : groups) {
        FoldedConv f;
        const std::string why = fold_group(grp, &f);
        if (!why.empty()) return seq.label() + " " + why;
        out->push_back(std::move(f));
    }
    return "";
}

// *out from the eval chain, or why it cannot run ("" = it ran).
std::string run_chain(const ModuleList<FusedSequential>& blocks, const ModuleList<FusedSequential>& deblocks,
                      const Tensor& x, PyramidOutput* out, bool bf16) {
    if (x.dtype() != DType::f32 || x.dim() != 4) return "input " + x.str() + " is not (B, C, H, W) f32";
    if (blocks.size() == 0 || blocks.size() != deblocks.size()) return "not one deblock per block";
    std::vector<std::vector<FoldedConv>> folded(blocks.size()), up(blocks.size());  // own the scales / biases
    std::vector<kernels::ChainLevel> levels(blocks.size());
    std::vector<Shape> block_shapes;
    const int64_t B = x.size(0);
    int64_t h = x.size(2), w = x.size(3), c_total = 0, Ho = 0, Wo = 0;
    for (size_t i = 0; i < blocks.size(); ++i) {
        std::string why = fold_sequential(blocks[i], &folded[i]);
        if (why.empty()) why = fold_sequential(deblocks[i], &up[i]);
        if (!why.empty()) return why;
        if (up[i].size() != 1 || !up[i][0].c.transposed)
            return deblocks[i].label() + " is not one ConvTranspose2d group";
        for (const FoldedConv& f : folded[i]) {
            levels[i].block.push_back(f.c);
            h = (h + 2 * f.c.pad - f.c.k) / f.c.stride + 1, w = (w + 2 * f.c.pad - f.c.k) / f.c.stride + 1;
        }
        if (h < 1 || w < 1) return blocks[i].label() + " leaves no output pixel";
        block_shapes.push_back({B, folded[i].back().c.co, h, w});
        const kernels::ChainConv& d = up[i][0].c;
        levels[i].deblock = d;
        levels[i].out_c0 = c_total;
        c_total += d.co;
        const int64_t uh = (h - 1) * d.stride + d.k, uw = (w - 1) * d.stride + d.k;
        if (i == 0) Ho = uh, Wo = uw;
        if (uh != Ho || uw != Wo) return "the deblock outputs differ in size";  // the layer path reports it
    }
    kernels::ChainOutput r;
    if (!kernels::conv_chain_forward_onednn(B, x.size(1), x.size(2), x.size(3), x.data<float>(), levels, c_total, Ho,
                                            Wo, &r, bf16))
        return std::string("oneDNN has no ") + (bf16 ? "bf16 " : "") + "primitive for input " + x.str();
    out->out = Tensor::from_storage(std::move(r.out), {B, c_total, Ho, Wo});
    out->block_outputs.clear();
    for (size_t i = 0; i < block_shapes.size(); ++i)
        out->block_outputs.push_back(Tensor::from_storage(std::move(r.block_out[i]), block_shapes[i]));
    return "";
}
#else
std::string run_chain(const ModuleList<FusedSequential>&, const ModuleList<FusedSequential>&, const Tensor&,
                      PyramidOutput*, bool) {
    return "built without oneDNN";
}
#endif

// Would the layer-by-layer forward record a backward?
bool records_grad(const ModuleList<FusedSequential>& blocks, const ModuleList<FusedSequential>& deblocks,
                  const Tensor& x) {
    if (!grad_enabled()) return false;
    if (x.requires_grad()) return true;
    for (const Module* m : {static_cast<const Module*>(&blocks), static_cast<const Module*>(&deblocks)})
        for (const NamedTensor& p : m->named_parameters())
            if (p.tensor.requires_grad()) return true;
    return false;
}

}  // namespace

PyramidOutput forward_pyramid(const ModuleList<FusedSequential>& blocks, const ModuleList<FusedSequential>& deblocks,
                              const Tensor& x, bool fused_inference, const std::string& label,
                              Precision precision) {
    PyramidOutput out;
    const bool eval = !blocks.is_training() && !deblocks.is_training() && !records_grad(blocks, deblocks, x);
    if (eval && precision == Precision::bf16) {  // no f32 stand-in: the caller asked for bf16
        const std::string why = run_chain(blocks, deblocks, x, &out, true);
        LSF_CHECK(why.empty(), "%s: the bf16 inference chain cannot run: %s", label.c_str(), why.c_str());
        count_fused_inference();
        return out;
    }
    if (fused_inference && eval) {
        const std::string why = run_chain(blocks, deblocks, x, &out, false);
        if (why.empty()) {
            count_fused_inference();
            return out;
        }
        report_fallback(label, "inference", why);
    }
    LSF_CHECK(blocks.size() == deblocks.size(), "%s: %zu blocks, %zu deblocks", label.c_str(), blocks.size(),
              deblocks.size());
    std::vector<Tensor> ups;
    Tensor h = x;
    for (size_t i = 0; i < blocks.size(); ++i) {
        h = blocks[i].forward(h);
        out.block_outputs.push_back(h);
        ups.push_back(deblocks[i].forward(h));
    }
    for (size_t i = 1; i < ups.size(); ++i)
        LSF_CHECK(ups[i].size(2) == ups[0].size(2) && ups[i].size(3) == ups[0].size(3),
                  "%s: deblock %zu gives %s, deblock 0 gives %s (input H, W must divide the strides)", label.c_str(),
                  i, ups[i].str().c_str(), ups[0].str().c_str());
    out.out = ups.size() == 1 ? ups[0] : concat(ups, 1);
    return out;
}

}  // namespace lsf::nn
