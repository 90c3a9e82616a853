// The int8 chain (see conv2d_chain_int8.h): quantisation, the plain reference, and the oneDNN
// chain. oneDNN 2.6 runs u8 x s8 convolutions with nhwc activations (brgconv:avx512_core_vnni;
// nChw16c u8 falls to ref_int8:any), takes the output scales only at primitive creation (no
// runtime scales for these kernels), so each Plan bakes them in, with the weights reordered once.
#include "lib/kernels/conv2d_chain_int8.h"

#ifdef LSF_WITH_ONEDNN
#include <dnnl.hpp>

#include <algorithm>
#include <cmath>

#include "lib/core/allocator.h"
#include "lib/core/check.h"
#include "lib/kernels/onednn_engine.h"

namespace lsf::kernels {

uint8_t quantize_u8(float x, float inv_step) {
    const float y = std::nearbyint(x * inv_step);
    return uint8_t(std::min(255.f, std::max(0.f, y)));
}

void quantize_rows_s8(const float* w, int64_t rows, int64_t n, int8_t* q, float* step) {
    for (int64_t r = 0; r < rows; ++r) {
        float m = 0.f;
        for (int64_t i = 0; i < n; ++i) m = std::max(m, std::abs(w[r * n + i]));
        const float s = m > 0.f ? m / 127.f : 1.f;
        step[r] = s;
        for (int64_t i = 0; i < n; ++i)
            q[r * n + i] = int8_t(std::min(127.f, std::max(-127.f, std::nearbyint(w[r * n + i] / s))));
    }
}

namespace {

float step_of(float max) { return max > 0.f ? max / 255.f : 1.f; }

// wf (rows, n) f32 -> c's s8 weights, bias in accumulator units and output scales.
void quantize_conv(const float* wf, const float* b, int64_t rows, int64_t n, float x_step, float y_step, Int8Conv* c) {
    c->w.resize(size_t(rows * n));
    c->bias_acc.resize(size_t(rows));
    c->out_scale.resize(size_t(rows));
    std::vector<float> wstep(static_cast<size_t>(rows));
    quantize_rows_s8(wf, rows, n, c->w.data(), wstep.data());
    for (int64_t o = 0; o < rows; ++o) {
        const float a = x_step * wstep[size_t(o)];  // the value of one accumulator unit
        c->bias_acc[size_t(o)] = (b ? b[o] : 0.f) / a;
        c->out_scale[size_t(o)] = a / y_step;
    }
}

}  // namespace

Int8Chain quantize_chain(const std::vector<ChainLevel>& levels, int64_t Ctot, const std::vector<float>& act_max) {
    size_t convs = 0;
    for (const ChainLevel& lv : levels) convs += lv.block.size();
    LSF_CHECK(act_max.size() == convs + 1, "int8 chain: %zu calibrated ranges for %zu block convs (+ the input)",
              act_max.size(), convs);
    Int8Chain q;
    q.Ctot = Ctot;
    q.x_step = step_of(act_max[0]);
    float step = q.x_step;
    size_t idx = 1;
    for (size_t i = 0; i < levels.size(); ++i) {
        const ChainLevel& lv = levels[i];
        Int8Level ql;
        for (size_t j = 0; j < lv.block.size(); ++j) {
            const ChainConv& c = lv.block[j];
            LSF_CHECK(!c.transposed && c.relu, "int8 chain: level %zu layer %zu is not a Conv2d + ReLU", i, j);
            const int64_t n = c.ci * c.k * c.k;
            std::vector<float> wf(size_t(c.co * n));
            for (int64_t o = 0; o < c.co; ++o)  // the folded weights as the f32 chain computes them
                for (int64_t t = 0; t < n; ++t)
                    wf[size_t(o * n + t)] = c.w_scale ? c.w[o * n + t] * c.w_scale[o] : c.w[o * n + t];
            Int8Conv qc;
            qc.ci = c.ci, qc.co = c.co, qc.k = c.k, qc.stride = c.stride, qc.pad = c.pad, qc.relu = true;
            const float y_step = step_of(act_max[idx++]);
            quantize_conv(wf.data(), c.b, c.co, n, step, y_step, &qc);
            ql.block.push_back(std::move(qc));
            step = y_step;
        }
        const ChainConv& d = lv.deblock;
        LSF_CHECK(d.transposed && d.k == d.stride && d.pad == 0, "int8 chain: level %zu deblock is not k = stride", i);
        const int64_t kk = int64_t(d.k) * d.k, rows = d.co * kk;
        std::vector<float> wc(static_cast<size_t>(rows * d.ci)), bc(static_cast<size_t>(rows));
        deblock_group_weights(d, 0, d.co, wc.data(), bc.data());
        ql.up.ci = d.ci, ql.up.co = rows, ql.up.relu = d.relu, ql.up.u8_out = false;
        quantize_conv(wc.data(), bc.data(), rows, d.ci, step, 1.f, &ql.up);
        ql.k = d.k, ql.deco = d.co, ql.out_c0 = lv.out_c0, ql.out_step = step;
        q.levels.push_back(std::move(ql));
    }
    return q;
}

// ---------------------------------------------------------------- reference

namespace {

// x (B, ci, h, w) u8 -> y (B, co, ho, wo), u8 or f32 (c.u8_out), the arithmetic of the header.
void conv_int8_ref(const Int8Conv& c, int64_t B, int64_t h, int64_t w, const uint8_t* x, uint8_t* yq, float* yf,
                   int64_t* ho_out, int64_t* wo_out) {
    const int64_t ho = (h + 2 * c.pad - c.k) / c.stride + 1, wo = (w + 2 * c.pad - c.k) / c.stride + 1;
    *ho_out = ho, *wo_out = wo;
#pragma omp parallel for collapse(2) schedule(static)
    for (int64_t b = 0; b < B; ++b)
        for (int64_t o = 0; o < c.co; ++o)
            for (int64_t i = 0; i < ho; ++i)
                for (int64_t j = 0; j < wo; ++j) {
                    int32_t acc = 0;
                    for (int64_t ci = 0; ci < c.ci; ++ci)
                        for (int a = 0; a < c.k; ++a) {
                            const int64_t y = i * c.stride - c.pad + a;
                            if (y < 0 || y >= h) continue;
                            for (int e = 0; e < c.k; ++e) {
                                const int64_t xx = j * c.stride - c.pad + e;
                                if (xx < 0 || xx >= w) continue;
                                acc += int32_t(x[((b * c.ci + ci) * h + y) * w + xx]) *
                                       int32_t(c.w[size_t(((o * c.ci + ci) * c.k + a) * c.k + e)]);
                            }
                        }
                    float v = (float(acc) + c.bias_acc[size_t(o)]) * c.out_scale[size_t(o)];
                    if (c.relu) v = std::max(v, 0.f);
                    const int64_t at = ((b * c.co + o) * ho + i) * wo + j;
                    if (c.u8_out) yq[at] = quantize_u8(v, 1.f);
                    else yf[at] = v;
                }
}

}  // namespace

void int8_chain_forward_ref(const Int8Chain& q, int64_t B, int64_t C, int64_t H, int64_t W, const float* x,
                            int64_t Ho, int64_t Wo, float* out, std::vector<std::vector<float>>* block_out) {
    std::vector<uint8_t> cur(size_t(B * C * H * W));
    const float inv = 1.f / q.x_step;
    for (size_t i = 0; i < cur.size(); ++i) cur[i] = quantize_u8(x[i], inv);
    int64_t h = H, w = W, c = C;
    if (block_out) block_out->clear();
    for (const Int8Level& lv : q.levels) {
        for (const Int8Conv& cv : lv.block) {
            LSF_CHECK(cv.ci == c, "int8 reference chain: %lld input channels, the conv takes %lld", (long long)c,
                      (long long)cv.ci);
            int64_t ho = 0, wo = 0;
            std::vector<uint8_t> next(size_t(B * cv.co * ((h + 2 * cv.pad - cv.k) / cv.stride + 1) *
                                             ((w + 2 * cv.pad - cv.k) / cv.stride + 1)));
            conv_int8_ref(cv, B, h, w, cur.data(), next.data(), nullptr, &ho, &wo);
            cur.swap(next);
            h = ho, w = wo, c = cv.co;
        }
        if (block_out) {
            block_out->emplace_back(cur.size());
            for (size_t i = 0; i < cur.size(); ++i) block_out->back()[i] = float(cur[i]) * lv.out_step;
        }
        LSF_CHECK(h * lv.k == Ho && w * lv.k == Wo, "int8 reference chain: a deblock gives %lld x %lld, not %lld x %lld",
                  (long long)(h * lv.k), (long long)(w * lv.k), (long long)Ho, (long long)Wo);
        std::vector<float> R(size_t(B * lv.up.co * h * w));
        int64_t ho = 0, wo = 0;
        conv_int8_ref(lv.up, B, h, w, cur.data(), nullptr, R.data(), &ho, &wo);
        const int k = lv.k;
        for (int64_t b = 0; b < B; ++b)
            for (int64_t o = 0; o < lv.deco; ++o)
                for (int a = 0; a < k; ++a)
                    for (int e = 0; e < k; ++e)
                        for (int64_t i = 0; i < h; ++i)
                            for (int64_t j = 0; j < w; ++j)
                                out[((b * q.Ctot + lv.out_c0 + o) * Ho + i * k + a) * Wo + j * k + e] =
                                    R[size_t(((b * lv.up.co + (o * k + a) * k + e) * h + i) * w + j)];
    }
}

// ---------------------------------------------------------------- oneDNN

using dnnl::memory;
using tag = memory::format_tag;
using dt = memory::data_type;

struct Int8ChainOnednn::Plan {
    struct Step {
        memory::desc src_md, w_md, b_md, dst_md, scratch_md;
        dnnl::primitive prim;
        std::shared_ptr<uint8_t> w;  // the weights in w_md, reordered once
        const float* bias = nullptr;
        std::string impl;
        int64_t ho = 0, wo = 0;
    };
    struct Level {
        std::vector<Step> block;
        memory::desc block_nchw;
        dnnl::reorder to_block_out;  // u8 -> f32 NCHW, times out_step
        std::vector<Step> up;        // one 1x1 conv per group of `group` deblock output channels
        int64_t h = 0, w = 0, group = 0, cbs = 0;
    };
    memory::desc x_user;
    dnnl::reorder x_reorder;  // f32 NCHW -> u8, times 1 / x_step
    std::vector<Level> levels;
    size_t scratch_bytes = 64;
};

namespace {

using Step = Int8ChainOnednn::Plan::Step;

dnnl::reorder scaled_reorder(const memory::desc& from, const memory::desc& to, float scale) {
    dnnl::primitive_attr attr;
    attr.set_output_scales(0, {scale});
    return dnnl::reorder(dnnl::reorder::primitive_desc(cpu_engine(), from, cpu_engine(), to, attr));
}

// Rows [r0, r0 + rows) of c on a (B, c.ci, h, w) u8 source (layout *src, or the primitive's pick).
Step make_step(const Int8Conv& c, int64_t r0, int64_t rows, int64_t B, int64_t h, int64_t w, const memory::desc* src) {
    Step s;
    const int64_t k = c.k;
    const ConvGeometry g = conv_geometry(h, w, k, c.stride, c.pad);
    s.ho = g.ho, s.wo = g.wo;
    const memory::desc src_md = src ? *src : memory::desc({B, c.ci, h, w}, dt::u8, tag::any);
    const memory::desc w_user({rows, c.ci, k, k}, dt::s8, tag::oihw), w_any({rows, c.ci, k, k}, dt::s8, tag::any);
    const memory::desc dst_md({B, rows, s.ho, s.wo}, c.u8_out ? dt::u8 : dt::f32, tag::any);
    s.b_md = memory::desc({rows}, dt::f32, tag::x);
    dnnl::primitive_attr attr;  // the output scales baked in (oneDNN 2.x: the bias before them)
    attr.set_output_scales(1 << 1, std::vector<float>(c.out_scale.begin() + r0, c.out_scale.begin() + r0 + rows));
    // int8 only where oneDNN has a JIT kernel, never its reference loops
    const dnnl::convolution_forward::primitive_desc pd =
        conv_inference_pd(src_md, w_any, s.b_md, dst_md, g, c.relu, attr, "int8 convolution without a JIT kernel");
    s.impl = pd.impl_info_str();
    s.src_md = pd.src_desc(), s.w_md = pd.weights_desc(), s.dst_md = pd.dst_desc();
    s.scratch_md = pd.scratchpad_desc();
    s.prim = dnnl::convolution_forward(pd);
    s.w = allocate_storage(s.w_md.get_size());
    dnnl::stream stream(cpu_engine());
    memory wu(w_user, cpu_engine(), const_cast<int8_t*>(c.w.data() + r0 * c.ci * k * k));
    memory wm(s.w_md, cpu_engine(), s.w.get());
    make_reorder(w_user, s.w_md).execute(stream, wu, wm);
    stream.wait();
    s.bias = c.bias_acc.data() + r0;
    return s;
}

std::unique_ptr<Int8ChainOnednn::Plan> make_plan(const Int8Chain& q, int64_t B, int64_t C, int64_t H, int64_t W,
                                                 int64_t Ho, int64_t Wo) {
    auto plan = std::make_unique<Int8ChainOnednn::Plan>();
    plan->x_user = memory::desc({B, C, H, W}, dt::f32, tag::nchw);
    const memory::desc* src = nullptr;
    int64_t h = H, w = W;
    for (const Int8Level& lv : q.levels) {
        if (lv.block.empty() || lv.out_c0 < 0 || lv.out_c0 + lv.deco > q.Ctot) return nullptr;
        Int8ChainOnednn::Plan::Level lp;
        for (const Int8Conv& c : lv.block) {
            lp.block.push_back(make_step(c, 0, c.co, B, h, w, src));
            src = &lp.block.back().dst_md;
            h = lp.block.back().ho, w = lp.block.back().wo;
        }
        lp.h = h, lp.w = w;
        if (h * lv.k != Ho || w * lv.k != Wo) return nullptr;
        lp.block_nchw = memory::desc({B, lv.block.back().co, h, w}, dt::f32, tag::nchw);
        lp.to_block_out = scaled_reorder(lp.block.back().dst_md, lp.block_nchw, lv.out_step);
        ChainConv d;
        d.co = lv.deco, d.k = lv.k, d.stride = lv.k;
        lp.group = deblock_group_size(d, B, h, w);
        if (!lp.group) return nullptr;
        const int64_t gkk = lp.group * lv.k * lv.k;
        for (int64_t r0 = 0; r0 < lv.up.co; r0 += gkk) lp.up.push_back(make_step(lv.up, r0, gkk, B, h, w, src));
        const memory::desc& r = lp.up[0].dst_md;
        if (r == memory::desc({B, gkk, h, w}, dt::f32, tag::nChw16c)) lp.cbs = 16;
        if (r == memory::desc({B, gkk, h, w}, dt::f32, tag::nhwc)) lp.cbs = gkk;
        if (!lp.cbs) return nullptr;
        plan->levels.push_back(std::move(lp));
        src = &plan->levels.back().block.back().dst_md;
    }
    plan->x_reorder = scaled_reorder(plan->x_user, plan->levels[0].block[0].src_md, 1.f / q.x_step);
    for (const auto& lp : plan->levels) {
        for (const Step& s : lp.block) plan->scratch_bytes = std::max(plan->scratch_bytes, s.scratch_md.get_size());
        for (const Step& s : lp.up) plan->scratch_bytes = std::max(plan->scratch_bytes, s.scratch_md.get_size());
    }
    return plan;
}

std::shared_ptr<uint8_t> run(const Step& s, const memory& src, uint8_t* scratch, dnnl::stream& st) {
    std::shared_ptr<uint8_t> dbuf = allocate_storage(s.dst_md.get_size());
    s.prim.execute(st, {{DNNL_ARG_SRC, src},
                        {DNNL_ARG_WEIGHTS, memory(s.w_md, cpu_engine(), s.w.get())},
                        {DNNL_ARG_BIAS, memory(s.b_md, cpu_engine(), const_cast<float*>(s.bias))},
                        {DNNL_ARG_DST, memory(s.dst_md, cpu_engine(), dbuf.get())},
                        {DNNL_ARG_SCRATCHPAD, memory(s.scratch_md, cpu_engine(), scratch)}});
    st.wait();
    return dbuf;
}

}  // namespace

Int8ChainOnednn::Int8ChainOnednn(Int8Chain q) : q_(std::move(q)) {}
Int8ChainOnednn::~Int8ChainOnednn() = default;

std::vector<std::string> Int8ChainOnednn::implementations() const {
    std::vector<std::string> v;
    if (!last_) return v;
    for (const auto& lp : last_->levels) {
        for (const Step& s : lp.block) v.push_back(s.impl);
        for (const Step& s : lp.up) v.push_back(s.impl);
    }
    return v;
}

bool Int8ChainOnednn::forward(int64_t B, int64_t C, int64_t H, int64_t W, const float* x, int64_t Ho, int64_t Wo,
                              ChainOutput* result, std::string* why) {
    std::lock_guard<std::mutex> lock(mu_);
    const std::vector<int64_t> key{B, C, H, W, Ho, Wo, primitive_threads()};  // onednn_engine.h
    auto it = plans_.find(key);
    if (it == plans_.end()) {
        std::unique_ptr<Plan> p;
        try {
            p = make_plan(q_, B, C, H, W, Ho, Wo);
            if (!p && why) *why = "the deblocks do not tile the output";
        } catch (const dnnl::error& e) {
            if (why) *why = std::string("oneDNN has no JIT int8 primitive for a layer (") + e.what() + ")";
        }
        it = plans_.emplace(key, std::move(p)).first;
    }
    Plan* p = it->second.get();
    if (!p) {
        if (why && why->empty()) *why = "oneDNN has no int8 primitive for this shape";
        return false;
    }
    last_ = p;
    dnnl::stream st(cpu_engine());
    std::shared_ptr<uint8_t> scratch = allocate_storage(p->scratch_bytes);
    std::shared_ptr<uint8_t> cur = allocate_storage(p->levels[0].block[0].src_md.get_size());
    memory src(p->levels[0].block[0].src_md, cpu_engine(), cur.get());
    memory xm(p->x_user, cpu_engine(), const_cast<float*>(x));
    p->x_reorder.execute(st, xm, src);
    st.wait();
    ChainOutput r;
    for (size_t i = 0; i < p->levels.size(); ++i) {
        const Plan::Level& lp = p->levels[i];
        const Int8Level& lv = q_.levels[i];
        for (const Step& s : lp.block) {
            cur = run(s, src, scratch.get(), st);
            src = memory(s.dst_md, cpu_engine(), cur.get());
        }
        r.block_out.push_back(allocate_storage(lp.block_nchw.get_size()));
        memory bo(lp.block_nchw, cpu_engine(), r.block_out.back().get());
        lp.to_block_out.execute(st, src, bo);
        st.wait();
        if (!r.out) r.out = allocate_storage(size_t(B * q_.Ctot * Ho * Wo) * sizeof(float));
        const int64_t gkk = lp.group * lv.k * lv.k;
        for (size_t g = 0; g < lp.up.size(); ++g) {
            std::shared_ptr<uint8_t> R = run(lp.up[g], src, scratch.get(), st);
            float* slice = reinterpret_cast<float*>(r.out.get()) + (lv.out_c0 + int64_t(g) * lp.group) * Ho * Wo;
            scatter_patches(reinterpret_cast<const float*>(R.get()), B, gkk, lp.cbs, lp.h, lp.w, lv.k, slice,
                            q_.Ctot * Ho * Wo);
        }
    }
    *result = std::move(r);
    return true;
}

}  // namespace lsf::kernels
#endif
