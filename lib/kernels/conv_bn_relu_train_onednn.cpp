// oneDNN training chains (see conv_bn_relu_train_onednn.h). One Plan per chain shape holds, per
// layer, the forward_training convolution and its backward-data and backward-weights primitives on
// the same blocked activation layouts (conv outputs nChw16c), plus the weight reorders; BN + ReLU
// and its backward are lib/kernels/bn_blocked.h on that layout (oneDNN's batch normalisation took
// 17.5 ms against 9.5 forward + backward per 128 x 200 x 176 layer here, and sums in a
// thread-dependent order). The plan's scratchpad is user-managed (one
// caching-allocator buffer per call, sized for the largest primitive), so concurrent calls do not
// share state. The bf16 plan (see the header) differs only in its data types: bf16 conv inputs,
// weights and diff_dst, f32 conv outputs, diff_src and diff_weights, plus two reorders per layer (the
// BN + ReLU output to the next layer's bf16 input, the BN gradient to bf16).
#include "lib/kernels/conv_bn_relu_train_onednn.h"

#ifdef LSF_WITH_ONEDNN
#include <dnnl.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "lib/core/allocator.h"
#include "lib/core/check.h"
#include "lib/kernels/bn_blocked.h"
#include "lib/kernels/onednn_engine.h"

namespace lsf::kernels {
namespace {

using dnnl::memory;
using tag = memory::format_tag;
using dt = memory::data_type;

struct Layer {
    int64_t ho = 0, wo = 0;
    memory::desc src_md, dst_md;  // blocked conv input and conv output (nChw16c; = BN data, and its gradients)
    memory::desc diff_src_md, ddst_md;  // the backward's diff_src (f32) and diff_dst; = src_md, dst_md in f32
    memory::desc w_user, w_fwd, w_bwd, dw_md;
    memory::desc scr_fwd, scr_bwd_d, scr_bwd_w;  // scratchpads (all in one buffer)
    dnnl::convolution_forward fwd;
    dnnl::convolution_backward_data bwd_d;
    dnnl::convolution_backward_weights bwd_w;
    dnnl::reorder w_to_fwd, w_to_bwd, dw_to_user;  // created only where the layouts differ
    dnnl::reorder to_next, dconv_to_ddst;          // bf16 only: f32 BN + ReLU output -> next src, dconv -> ddst
};

struct Plan {
    bool bf16 = false;
    memory::desc x_user, y_user;
    dnnl::reorder x_in, y_out, dy_in, dx_out;
    std::vector<Layer> layers;
    size_t scratch_bytes = 64;
};

// bf16 primitives only where oneDNN has a native AVX512_BF16 / AMX kernel: not its reference loops,
// nor the bf16 emulation on plain AVX-512 (slower than the f32 chain).
void require_native_bf16(const char* impl) {
    const std::string s(impl);
    if (s.find("avx512_core_bf16") == std::string::npos && s.find("amx") == std::string::npos)
        throw dnnl::error(dnnl_unimplemented, "bf16 convolution without a native AVX512_BF16 kernel");
}

// Layer l on a (B, c.ci, h, w) input in layout `src` (blocked_act_md of `act` when null); its output
// is f32 nChw16c (c.co % 16 == 0, checked by make_plan) for the BN kernels. `act` is the type of the
// conv input, the weights and the backward's diff_dst; `diff_src` the backward's requested diff_src
// layout (l > 0: the previous layer's dst_md; null: src in f32, or `any` at bf16 layer 0).
Layer make_layer(const ConvBnLayer& c, int64_t B, int64_t h, int64_t w, const memory::desc* src,
                 const memory::desc* diff_src, dt act, size_t* scratch) {
    Layer L;
    const int64_t k = c.k, st = c.stride, p = c.pad;
    L.ho = (h + 2 * p - k) / st + 1, L.wo = (w + 2 * p - k) / st + 1;
    const memory::dims strides{st, st}, pad_l{p, p};
    const memory::dims pad_r{(L.ho - 1) * st + k - h - p, (L.wo - 1) * st + k - w - p};  // floor of the tail
    L.w_user = memory::desc({c.co, c.ci, k, k}, dt::f32, tag::oihw);
    const memory::desc w_any({c.co, c.ci, k, k}, act, tag::any), dw_any({c.co, c.ci, k, k}, dt::f32, tag::any);
    const bool bf16 = act == dt::bf16;
    dnnl::primitive_attr attr;
    attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
    const auto alg = dnnl::algorithm::convolution_direct;
    dnnl::convolution_forward::primitive_desc fpd(
        dnnl::convolution_forward::desc(dnnl::prop_kind::forward_training, alg,
                                        src ? *src : blocked_act_md(B, c.ci, h, w, act), w_any,
                                        memory::desc({B, c.co, L.ho, L.wo}, dt::f32, tag::nChw16c), strides, pad_l,
                                        pad_r),
        attr, cpu_engine());
    if (bf16) require_native_bf16(fpd.impl_info_str());
    L.src_md = fpd.src_desc(), L.dst_md = fpd.dst_desc(), L.w_fwd = fpd.weights_desc();
    L.ddst_md = bf16 ? memory::desc({B, c.co, L.ho, L.wo}, dt::bf16, tag::nChw16c) : L.dst_md;
    const memory::desc ds_req = diff_src ? *diff_src : bf16 ? blocked_act_md(B, c.ci, h, w, dt::f32) : L.src_md;
    dnnl::convolution_backward_data::primitive_desc dpd(
        dnnl::convolution_backward_data::desc(alg, ds_req, w_any, L.ddst_md, strides, pad_l, pad_r), attr,
        cpu_engine(), fpd);
    dnnl::convolution_backward_weights::primitive_desc wpd(
        dnnl::convolution_backward_weights::desc(alg, L.src_md, bf16 ? dw_any : w_any, L.ddst_md, strides, pad_l,
                                                 pad_r),
        attr, cpu_engine(), fpd);
    if (bf16) require_native_bf16(dpd.impl_info_str()), require_native_bf16(wpd.impl_info_str());
    L.diff_src_md = dpd.diff_src_desc();
    LSF_CHECK((diff_src || !bf16 ? L.diff_src_md == ds_req : true) && dpd.diff_dst_desc() == L.ddst_md &&
                  wpd.src_desc() == L.src_md && wpd.diff_dst_desc() == L.ddst_md,
              "conv_bn_relu_chain: oneDNN changed the activation layout of a backward pass");
    L.w_bwd = dpd.weights_desc(), L.dw_md = wpd.diff_weights_desc();
    if (bf16) L.dconv_to_ddst = make_reorder(L.dst_md, L.ddst_md);
    L.fwd = dnnl::convolution_forward(fpd);
    L.bwd_d = dnnl::convolution_backward_data(dpd);
    L.bwd_w = dnnl::convolution_backward_weights(wpd);
    if (L.w_fwd != L.w_user) L.w_to_fwd = make_reorder(L.w_user, L.w_fwd);
    if (L.w_bwd != L.w_user) L.w_to_bwd = make_reorder(L.w_user, L.w_bwd);
    if (L.dw_md != L.w_user) L.dw_to_user = make_reorder(L.dw_md, L.w_user);
    L.scr_fwd = fpd.scratchpad_desc(), L.scr_bwd_d = dpd.scratchpad_desc(), L.scr_bwd_w = wpd.scratchpad_desc();
    for (const memory::desc* s : {&L.scr_fwd, &L.scr_bwd_d, &L.scr_bwd_w})
        *scratch = std::max(*scratch, s->get_size());
    return L;
}

std::unique_ptr<Plan> make_plan(int64_t B, int64_t C, int64_t H, int64_t W, const std::vector<ConvBnLayer>& layers,
                                bool bf16) {
    auto plan = std::make_unique<Plan>();
    plan->bf16 = bf16;
    const dt act = bf16 ? dt::bf16 : dt::f32;
    int64_t c = C, h = H, w = W;
    for (const ConvBnLayer& l : layers) {
        if (l.ci != c || l.co % kBlk != 0 || l.co < 1 || l.k < 1 || l.stride < 1 || l.pad < 0) return nullptr;
        Layer* prev = plan->layers.empty() ? nullptr : &plan->layers.back();
        // Layer l > 0 reads the previous layer's output: that f32 layout itself, or its bf16 twin.
        const memory::desc src_b = prev && bf16 ? memory::desc({B, c, h, w}, dt::bf16, tag::nChw16c) : memory::desc();
        const memory::desc* src = !prev ? nullptr : bf16 ? &src_b : &prev->dst_md;
        Layer L = make_layer(l, B, h, w, src, prev && bf16 ? &prev->dst_md : nullptr, act, &plan->scratch_bytes);
        if (prev && bf16) prev->to_next = make_reorder(prev->dst_md, L.src_md);
        c = l.co, h = L.ho, w = L.wo;
        plan->layers.push_back(std::move(L));
    }
    plan->x_user = memory::desc({B, C, H, W}, dt::f32, tag::nchw);
    plan->y_user = memory::desc({B, c, h, w}, dt::f32, tag::nchw);
    plan->x_in = make_reorder(plan->x_user, plan->layers.front().src_md);
    plan->dx_out = make_reorder(plan->layers.front().diff_src_md, plan->x_user);
    plan->y_out = make_reorder(plan->layers.back().dst_md, plan->y_user);
    plan->dy_in = make_reorder(plan->y_user, plan->layers.back().dst_md);
    return plan;
}

PlanCache<Plan>& plans() {
    static auto* c = new PlanCache<Plan>();  // never destroyed (static order)
    return *c;
}

// The plan for this chain, created on first use; nullptr when oneDNN cannot run it.
Plan* get_plan(int64_t B, int64_t C, int64_t H, int64_t W, const std::vector<ConvBnLayer>& layers, bool bf16) {
    std::vector<int64_t> key{B, C, H, W, int64_t(bf16)};
    for (const ConvBnLayer& l : layers) {
        int64_t eps_bits = 0;
        std::memcpy(&eps_bits, &l.eps, sizeof eps_bits);
        key.insert(key.end(), {l.ci, l.co, l.k, l.stride, l.pad, eps_bits});
    }
    return plans().get(key, [&] { return make_plan(B, C, H, W, layers, bf16); });
}

memory mem(const memory::desc& md, const void* p) { return memory(md, cpu_engine(), const_cast<void*>(p)); }
std::shared_ptr<uint8_t> alloc(const memory::desc& md) { return allocate_storage(md.get_size()); }
void run(const dnnl::reorder& r, dnnl::stream& st, memory from, memory to) { r.execute(st, from, to); }

// The weights in layout `want`: the user buffer itself, or its reorder into *buf.
memory weights_as(const memory::desc& user, const float* w, const memory::desc& want, const dnnl::reorder& r,
                  dnnl::stream& st, std::shared_ptr<uint8_t>* buf) {
    if (want == user) return mem(user, w);
    *buf = alloc(want);
    memory m = mem(want, buf->get());
    run(r, st, mem(user, w), m);
    return m;
}

}  // namespace

struct ConvBnChainSaved {
    const Plan* plan = nullptr;
    int64_t B = 0;
    // Per layer: the conv input (the previous layer's BN + ReLU output; bf16 in the bf16 plan), the
    // conv output (BN input), batch mean and 1 / sqrt(var + eps), and the f32 BN scale and shift (the
    // bf16 backward recomputes a layer's f32 output, its ReLU mask, from them); `last` is the last
    // layer's BN + ReLU output (its ReLU mask).
    std::vector<std::shared_ptr<uint8_t>> input, conv_out;
    std::shared_ptr<uint8_t> last;
    std::vector<std::vector<double>> mean, invstd;
    std::vector<std::vector<float>> scale, shift;
};

namespace {
float* fptr(const std::shared_ptr<uint8_t>& b) { return reinterpret_cast<float*>(b.get()); }

// BN (batch statistics) + ReLU of layer l's conv output into *y; fills mean, var, invstd, scale, shift.
void bn_relu_forward(const Layer& L, const ConvBnLayer& c, int64_t B, const float* x, float* y, std::vector<double>* mean,
                     std::vector<double>* var, std::vector<double>* invstd, std::vector<float>* scale_out,
                     std::vector<float>* shift_out) {
    const int64_t CB = c.co / kBlk, HW = L.ho * L.wo;
    mean->assign(size_t(c.co), 0.0), var->assign(size_t(c.co), 0.0), invstd->assign(size_t(c.co), 0.0);
    bn_stats_blocked(x, B, CB, HW, mean->data(), var->data());
    std::vector<float>& scale = *scale_out;
    std::vector<float>& shift = *shift_out;
    scale.assign(size_t(c.co), 0.f), shift.assign(size_t(c.co), 0.f);
    for (size_t k = 0; k < scale.size(); ++k) {
        (*invstd)[k] = 1.0 / std::sqrt((*var)[k] + c.eps);
        const double sc = double(c.gamma[k]) * (*invstd)[k];
        scale[k] = float(sc), shift[k] = float(double(c.beta[k]) - (*mean)[k] * sc);
    }
    bn_relu_apply_blocked(x, y, B, CB, HW, scale.data(), shift.data());
}
}  // namespace

bool conv_bn_relu_chain_forward_train(int64_t B, int64_t C, int64_t H, int64_t W, const float* x,
                                      const std::vector<ConvBnLayer>& layers, ConvBnChainForward* out, bool bf16) {
    if (layers.empty()) return false;
    const Plan* p = get_plan(B, C, H, W, layers, bf16);
    if (!p) return false;
    dnnl::stream st(cpu_engine());
    auto s = std::make_shared<ConvBnChainSaved>();
    s->plan = p, s->B = B;
    std::shared_ptr<uint8_t> scratch = allocate_storage(p->scratch_bytes);
    const size_t n = layers.size();
    ConvBnChainForward r;
    s->input.push_back(alloc(p->layers[0].src_md));
    run(p->x_in, st, mem(p->x_user, x), mem(p->layers[0].src_md, s->input[0].get()));
    for (size_t l = 0; l < n; ++l) {
        const Layer& L = p->layers[l];
        const ConvBnLayer& c = layers[l];
        std::shared_ptr<uint8_t> wbuf;
        memory wm = weights_as(L.w_user, c.w, L.w_fwd, L.w_to_fwd, st, &wbuf);
        s->conv_out.push_back(alloc(L.dst_md));
        L.fwd.execute(st, {{DNNL_ARG_SRC, mem(L.src_md, s->input[l].get())},
                           {DNNL_ARG_WEIGHTS, wm},
                           {DNNL_ARG_DST, mem(L.dst_md, s->conv_out[l].get())},
                           {DNNL_ARG_SCRATCHPAD, mem(L.scr_fwd, scratch.get())}});
        st.wait();  // before wbuf is released and the BN reads the result
        std::shared_ptr<uint8_t> y = alloc(L.dst_md);
        r.mean.emplace_back(), r.var.emplace_back(), s->invstd.emplace_back();
        s->scale.emplace_back(), s->shift.emplace_back();
        bn_relu_forward(L, c, B, fptr(s->conv_out[l]), fptr(y), &r.mean.back(), &r.var.back(), &s->invstd.back(),
                        &s->scale.back(), &s->shift.back());
        s->mean.push_back(r.mean.back());
        if (l + 1 < n && p->bf16) {  // the next conv's input: this output rounded to bf16
            s->input.push_back(alloc(p->layers[l + 1].src_md));
            run(L.to_next, st, mem(L.dst_md, y.get()), mem(p->layers[l + 1].src_md, s->input.back().get()));
            st.wait();
        } else if (l + 1 < n) {
            s->input.push_back(std::move(y));
        } else {
            s->last = std::move(y);
        }
    }
    r.Ho = p->layers.back().ho, r.Wo = p->layers.back().wo;
    r.y = allocate_storage(p->y_user.get_size());
    run(p->y_out, st, mem(p->layers.back().dst_md, s->last.get()), mem(p->y_user, r.y.get()));
    st.wait();
    r.saved = std::move(s);
    *out = std::move(r);
    return true;
}

void conv_bn_relu_chain_backward_train(const ConvBnChainSaved& s, const std::vector<ConvBnLayer>& layers,
                                       const float* dy, float* dx, const std::vector<float*>& dw,
                                       const std::vector<float*>& dgamma, const std::vector<float*>& dbeta) {
    const Plan* p = s.plan;
    const size_t n = layers.size();
    LSF_CHECK(n == p->layers.size() && dw.size() == n && dgamma.size() == n && dbeta.size() == n,
              "conv_bn_relu_chain backward: %zu layers, %zu planned, %zu / %zu / %zu gradients", n, p->layers.size(),
              dw.size(), dgamma.size(), dbeta.size());
    dnnl::stream st(cpu_engine());
    std::shared_ptr<uint8_t> scratch = allocate_storage(p->scratch_bytes);
    std::shared_ptr<uint8_t> g = alloc(p->layers.back().dst_md);  // d(BN + ReLU output) of layer l
    run(p->dy_in, st, mem(p->y_user, dy), mem(p->layers.back().dst_md, g.get()));
    st.wait();
    for (size_t l = n; l-- > 0;) {
        const Layer& L = p->layers[l];
        const ConvBnLayer& c = layers[l];
        std::shared_ptr<uint8_t> dconv = alloc(L.dst_md);
        std::vector<double> sum_g(size_t(c.co)), sum_gxhat(size_t(c.co));
        // This layer's f32 output, the ReLU mask: saved, or (bf16, l < n - 1) recomputed bit for bit.
        std::shared_ptr<uint8_t> yb = l + 1 < n ? s.input[l + 1] : s.last;
        if (p->bf16 && l + 1 < n) {
            yb = alloc(L.dst_md);
            bn_relu_apply_blocked(fptr(s.conv_out[l]), fptr(yb), s.B, c.co / kBlk, L.ho * L.wo, s.scale[l].data(),
                                  s.shift[l].data());
        }
        bn_relu_backward_blocked(fptr(g), fptr(yb), fptr(s.conv_out[l]), fptr(dconv), s.B, c.co / kBlk, L.ho * L.wo,
                                 s.mean[l].data(), s.invstd[l].data(), c.gamma, sum_g.data(), sum_gxhat.data());
        for (int64_t k = 0; k < c.co; ++k) dgamma[l][k] = float(sum_gxhat[size_t(k)]), dbeta[l][k] = float(sum_g[size_t(k)]);
        g.reset(), yb.reset();
        if (p->bf16) {  // the conv gradient rounded to bf16 for both backward convolutions
            std::shared_ptr<uint8_t> db = alloc(L.ddst_md);
            run(L.dconv_to_ddst, st, mem(L.dst_md, dconv.get()), mem(L.ddst_md, db.get()));
            st.wait();
            dconv = std::move(db);
        }
        std::shared_ptr<uint8_t> dwbuf = L.dw_md == L.w_user ? nullptr : alloc(L.dw_md);
        memory dwm = mem(L.dw_md, dwbuf ? static_cast<void*>(dwbuf.get()) : static_cast<void*>(dw[l]));
        L.bwd_w.execute(st, {{DNNL_ARG_SRC, mem(L.src_md, s.input[l].get())},
                             {DNNL_ARG_DIFF_DST, mem(L.ddst_md, dconv.get())},
                             {DNNL_ARG_DIFF_WEIGHTS, dwm},
                             {DNNL_ARG_SCRATCHPAD, mem(L.scr_bwd_w, scratch.get())}});
        if (dwbuf) run(L.dw_to_user, st, dwm, mem(L.w_user, dw[l]));
        if (l > 0 || dx) {
            std::shared_ptr<uint8_t> wbuf;
            memory wm = weights_as(L.w_user, c.w, L.w_bwd, L.w_to_bwd, st, &wbuf);
            g = alloc(L.diff_src_md);
            L.bwd_d.execute(st, {{DNNL_ARG_DIFF_DST, mem(L.ddst_md, dconv.get())},
                                 {DNNL_ARG_WEIGHTS, wm},
                                 {DNNL_ARG_DIFF_SRC, mem(L.diff_src_md, g.get())},
                                 {DNNL_ARG_SCRATCHPAD, mem(L.scr_bwd_d, scratch.get())}});
            st.wait();  // before wbuf is released
        }
        st.wait();  // before dconv and dwbuf are released
    }
    if (dx) {
        run(p->dx_out, st, mem(p->layers[0].diff_src_md, g.get()), mem(p->x_user, dx));
        st.wait();
    }
}

int conv_bn_relu_chain_plan_count() { return plans().count(); }

}  // namespace lsf::kernels
#endif
