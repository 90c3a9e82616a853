// forward_pyramid: see pyramid.h (the eval chain folds BN exactly as the unfused modules compute it).
#include "nn/fused/pyramid.h"

#include <algorithm>
#include <cmath>

#include "lib/autograd/autograd.h"
#include "lib/kernels/conv2d_chain_int8.h"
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

// The folded pyramid: the levels the oneDNN chains take, with the folded scales / biases they point to.
struct FoldedPyramid {
    std::vector<std::vector<FoldedConv>> folded, up;  // own the scales / biases
    std::vector<kernels::ChainLevel> levels;
    std::vector<Shape> block_shapes;
    int64_t c_total = 0, Ho = 0, Wo = 0;
};

// *fp for input x, or why the pyramid cannot be folded ("" = folded).
std::string fold_pyramid(const ModuleList<FusedSequential>& blocks, const ModuleList<FusedSequential>& deblocks,
                         const Tensor& x, FoldedPyramid* fp) {
    if (x.dtype() != DType::f32 || x.dim() != 4) return "input " + x.str() + " is not (B, C, H, W) f32";
    if (blocks.size() == 0 || blocks.size() != deblocks.size()) return "not one deblock per block";
    fp->folded.assign(blocks.size(), {});
    fp->up.assign(blocks.size(), {});
    fp->levels.assign(blocks.size(), {});
    const int64_t B = x.size(0);
    int64_t h = x.size(2), w = x.size(3);
    for (size_t i = 0; i < blocks.size(); ++i) {
        std::string why = fold_sequential(blocks[i], &fp->folded[i]);
        if (why.empty()) why = fold_sequential(deblocks[i], &fp->up[i]);
        if (!why.empty()) return why;
        if (fp->up[i].size() != 1 || !fp->up[i][0].c.transposed)
            return deblocks[i].label() + " is not one ConvTranspose2d group";
        for (const FoldedConv& f : fp->folded[i]) {
            fp->levels[i].block.push_back(f.c);
            h = (h + 2 * f.c.pad - f.c.k) / f.c.stride + 1, w = (w + 2 * f.c.pad - f.c.k) / f.c.stride + 1;
        }
        if (h < 1 || w < 1) return blocks[i].label() + " leaves no output pixel";
        fp->block_shapes.push_back({B, fp->folded[i].back().c.co, h, w});
        const kernels::ChainConv& d = fp->up[i][0].c;
        fp->levels[i].deblock = d;
        fp->levels[i].out_c0 = fp->c_total;
        fp->c_total += d.co;
        const int64_t uh = (h - 1) * d.stride + d.k, uw = (w - 1) * d.stride + d.k;
        if (i == 0) fp->Ho = uh, fp->Wo = uw;
        if (uh != fp->Ho || uw != fp->Wo) return "the deblock outputs differ in size";  // the layer path reports it
    }
    return "";
}

void take_output(kernels::ChainOutput&& r, const FoldedPyramid& fp, int64_t B, PyramidOutput* out) {
    out->out = Tensor::from_storage(std::move(r.out), {B, fp.c_total, fp.Ho, fp.Wo});
    out->block_outputs.clear();
    for (size_t i = 0; i < fp.block_shapes.size(); ++i)
        out->block_outputs.push_back(Tensor::from_storage(std::move(r.block_out[i]), fp.block_shapes[i]));
}

// *out from the eval chain, or why it cannot run ("" = it ran). stats: the f32 chain's activation
// ranges (the int8 calibration).
std::string run_chain(const ModuleList<FusedSequential>& blocks, const ModuleList<FusedSequential>& deblocks,
                      const Tensor& x, PyramidOutput* out, bool bf16, kernels::ChainStats* stats = nullptr) {
    FoldedPyramid fp;
    const std::string why = fold_pyramid(blocks, deblocks, x, &fp);
    if (!why.empty()) return why;
    kernels::ChainOutput r;
    if (!kernels::conv_chain_forward_onednn(x.size(0), x.size(1), x.size(2), x.size(3), x.data<float>(), fp.levels,
                                            fp.c_total, fp.Ho, fp.Wo, &r, bf16, stats))
        return std::string("oneDNN has no ") + (bf16 ? "bf16 " : "") + "primitive for input " + x.str();
    take_output(std::move(r), fp, x.size(0), out);
    return "";
}
#else
std::string run_chain(const ModuleList<FusedSequential>&, const ModuleList<FusedSequential>&, const Tensor&,
                      PyramidOutput*, bool, void* = nullptr) {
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
                              Precision precision, Int8Pyramid* int8) {
    PyramidOutput out;
    const bool eval = !blocks.is_training() && !deblocks.is_training() && !records_grad(blocks, deblocks, x);
    if (eval && precision == Precision::bf16) {  // no f32 stand-in: the caller asked for bf16
        const std::string why = run_chain(blocks, deblocks, x, &out, true);
        LSF_CHECK(why.empty(), "%s: the bf16 inference chain cannot run: %s", label.c_str(), why.c_str());
        count_fused_inference();
        return out;
    }
    if (eval && int8 && (int8->calibrating() || precision == Precision::int8)) {  // no f32 stand-in either
        const bool cal = int8->calibrating();
        const std::string why = cal ? int8->calibrate(blocks, deblocks, x, &out) : int8->run(blocks, deblocks, x, &out);
        LSF_CHECK(why.empty(), "%s: the int8 %s cannot run: %s", label.c_str(),
                  cal ? "calibration (f32 eval chain)" : "inference chain", why.c_str());
        count_fused_inference();
        return out;
    }
    LSF_CHECK(!(eval && precision == Precision::int8), "%s: int8 inference needs a calibration (Detector3D::calibrate_int8)",
              label.c_str());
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

// ---------------------------------------------------------------- int8

#ifdef LSF_WITH_ONEDNN
struct Int8Pyramid::Chain {
    std::unique_ptr<kernels::Int8ChainOnednn> onednn;
};

namespace {
// The quantised chain, made from the folded weights on first use.
kernels::Int8ChainOnednn& quantized(std::unique_ptr<Int8Pyramid::Chain>& chain, const FoldedPyramid& fp,
                                    const std::vector<float>& act_max) {
    if (!chain) {
        chain = std::make_unique<Int8Pyramid::Chain>();
        chain->onednn = std::make_unique<kernels::Int8ChainOnednn>(kernels::quantize_chain(fp.levels, fp.c_total, act_max));
    }
    return *chain->onednn;
}
}  // namespace
#else
struct Int8Pyramid::Chain {};
#endif

Int8Pyramid::Int8Pyramid() = default;
Int8Pyramid::~Int8Pyramid() = default;

void Int8Pyramid::begin_calibration() {
    cal_ = Int8Calibration();
    chain_.reset();
    calibrating_ = true;
}

void Int8Pyramid::end_calibration() { calibrating_ = false; }

void Int8Pyramid::set_calibration(const Int8Calibration& c, const std::string& label) {
    LSF_CHECK(c.frames > 0 && c.act_max.size() >= 2, "%s: an int8 calibration needs at least one frame", label.c_str());
    LSF_CHECK(c.input_min >= 0.f,
              "%s: the int8 chain takes u8 inputs, but the calibration saw an input value %g < 0 (no ReLU before it?)",
              label.c_str(), double(c.input_min));
    cal_ = c;
    chain_.reset();
}

std::vector<std::string> Int8Pyramid::implementations() const {
#ifdef LSF_WITH_ONEDNN
    if (chain_ && chain_->onednn) return chain_->onednn->implementations();
#endif
    return {};
}

#ifdef LSF_WITH_ONEDNN
std::string Int8Pyramid::calibrate(const ModuleList<FusedSequential>& blocks,
                                   const ModuleList<FusedSequential>& deblocks, const Tensor& x, PyramidOutput* out) {
    kernels::ChainStats st;
    const std::string why = run_chain(blocks, deblocks, x, out, false, &st);
    if (!why.empty()) return why;
    if (cal_.frames == 0) {
        cal_.act_max = st.act_max, cal_.input_min = st.input_min;
    } else {
        if (st.act_max.size() != cal_.act_max.size()) return "the calibration frames ran different chains";
        for (size_t i = 0; i < st.act_max.size(); ++i) cal_.act_max[i] = std::max(cal_.act_max[i], st.act_max[i]);
        cal_.input_min = std::min(cal_.input_min, st.input_min);
    }
    cal_.frames += int(x.size(0));
    return "";
}

std::string Int8Pyramid::run(const ModuleList<FusedSequential>& blocks, const ModuleList<FusedSequential>& deblocks,
                             const Tensor& x, PyramidOutput* out) {
    if (cal_.frames == 0) return "it has no calibration (Detector3D::calibrate_int8 first)";
    FoldedPyramid fp;
    std::string why = fold_pyramid(blocks, deblocks, x, &fp);
    if (!why.empty()) return why;
    kernels::ChainOutput r;
    if (!quantized(chain_, fp, cal_.act_max).forward(x.size(0), x.size(1), x.size(2), x.size(3), x.data<float>(), fp.Ho, fp.Wo, &r, &why))
        return why + " (input " + x.str() + ")";
    take_output(std::move(r), fp, x.size(0), out);
    return "";
}
std::string Int8Pyramid::run_reference(const ModuleList<FusedSequential>& blocks,
                                       const ModuleList<FusedSequential>& deblocks, const Tensor& x,
                                       PyramidOutput* out) {
    FoldedPyramid fp;
    const std::string why = fold_pyramid(blocks, deblocks, x, &fp);
    if (!why.empty()) return why;
    const kernels::Int8Chain& q = quantized(chain_, fp, cal_.act_max).chain();
    const int64_t B = x.size(0);
    out->out = Tensor::empty({B, fp.c_total, fp.Ho, fp.Wo}, DType::f32);
    std::vector<std::vector<float>> bo;
    kernels::int8_chain_forward_ref(q, B, x.size(1), x.size(2), x.size(3), x.data<float>(),
                                    fp.Ho, fp.Wo, out->out.data<float>(), &bo);
    out->block_outputs.clear();
    for (size_t i = 0; i < bo.size(); ++i) {
        out->block_outputs.push_back(Tensor::empty(fp.block_shapes[i], DType::f32));
        std::copy(bo[i].begin(), bo[i].end(), out->block_outputs.back().data<float>());
    }
    return "";
}

#else
std::string Int8Pyramid::calibrate(const ModuleList<FusedSequential>&, const ModuleList<FusedSequential>&,
                                   const Tensor&, PyramidOutput*) {
    return "built without oneDNN";
}
std::string Int8Pyramid::run(const ModuleList<FusedSequential>&, const ModuleList<FusedSequential>&, const Tensor&,
                             PyramidOutput*) {
    return "built without oneDNN";
}
#endif

}  // namespace lsf::nn
