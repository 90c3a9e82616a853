// oneDNN conv chains (see conv2d_chain_onednn.h). One Plan per chain shape holds a forward_inference
// convolution primitive per block layer, each created with the previous layer's destination layout
// as its source layout (so no reorder between layers), the ReLU as an eltwise post-op, a user-managed
// scratchpad (one buffer from the caching allocator, sized for the largest layer), and the reorders
// of the input and of the block outputs. Each deblock is a 1x1 conv (per group of output channels)
// on the blocked block output, followed by one copy that un-blocks it and places the k x k patches.
// A Plan's mutex serialises runs.
#include "lib/kernels/conv2d_chain_onednn.h"

#ifdef LSF_WITH_ONEDNN
#include <dnnl.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <string>

#include "lib/core/allocator.h"
#include "lib/kernels/onednn_engine.h"

namespace lsf::kernels {
namespace {

using dnnl::memory;
using tag = memory::format_tag;
using dt = memory::data_type;

struct Step {
    memory::desc w_user, w_md, b_md, src_md, dst_md, scratch_md;
    dnnl::primitive prim;
    dnnl::reorder w_reorder;  // w_user -> w_md when they differ
    int64_t ho = 0, wo = 0;
};

struct LevelPlan {
    std::vector<Step> block;
    memory::desc block_nchw;  // the NCHW block output (block_outputs)
    dnnl::reorder to_block_out;
    int64_t h = 0, w = 0;     // the block output's size
    // The deblock as a 1x1 conv with group * k * k output channels (one per output channel and
    // patch position), run once per group of `group` deblock output channels.
    Step up;
    int64_t group = 0;
    int64_t cbs = 0;  // channels per block of its result: 16 (nChw16c) or all (nhwc)
};

struct Plan {
    std::mutex mu;
    memory::desc x_user;
    dnnl::reorder x_reorder;  // x_user -> levels[0].block[0].src_md when they differ
    std::vector<LevelPlan> levels;
    size_t scratch_bytes = 64;
};

// One block conv on a (B, c.ci, h, w) source in layout `src` (blocked_act_md of `act` when null),
// weights and activations of type `act` (f32 or bf16), destination of type `out`, f32 bias.
Step make_step(const ChainConv& c, int64_t B, int64_t h, int64_t w, const memory::desc* src, dt act, dt out) {
    Step s;
    const int64_t k = c.k;
    const ConvGeometry g = conv_geometry(h, w, k, c.stride, c.pad);
    s.ho = g.ho, s.wo = g.wo;
    s.w_user = memory::desc({c.co, c.ci, k, k}, dt::f32, tag::oihw);
    s.b_md = memory::desc({c.co}, dt::f32, tag::x);
    const memory::desc src_md = src ? *src : blocked_act_md(B, c.ci, h, w, act);
    const memory::desc w_any({c.co, c.ci, k, k}, act, tag::any), dst_md = blocked_act_md(B, c.co, s.ho, s.wo, out);
    // bf16 only where oneDNN has a JIT kernel (jit_bf16 / brgconv on AVX512_BF16), never its reference loops.
    const dnnl::convolution_forward::primitive_desc pd =
        conv_inference_pd(src_md, w_any, s.b_md, dst_md, g, c.relu, dnnl::primitive_attr(),
                          act == dt::bf16 ? "bf16 convolution without a JIT kernel" : nullptr);
    s.src_md = pd.src_desc(), s.w_md = pd.weights_desc(), s.dst_md = pd.dst_desc();
    s.scratch_md = pd.scratchpad_desc();
    s.prim = dnnl::convolution_forward(pd);
    if (s.w_md != s.w_user) s.w_reorder = make_reorder(s.w_user, s.w_md);
    return s;
}

std::unique_ptr<Plan> make_plan(int64_t B, int64_t C, int64_t H, int64_t W, const std::vector<ChainLevel>& levels,
                                int64_t Ctot, int64_t Ho, int64_t Wo, bool bf16) {
    const dt act = bf16 ? dt::bf16 : dt::f32;
    auto plan = std::make_unique<Plan>();
    plan->x_user = memory::desc({B, C, H, W}, dt::f32, tag::nchw);
    const memory::desc* src = nullptr;  // level 0's first layer picks its source layout
    int64_t h = H, w = W;
    for (const ChainLevel& lv : levels) {
        if (lv.block.empty() || lv.out_c0 < 0 || lv.out_c0 + lv.deblock.co > Ctot) return nullptr;
        LevelPlan lp;
        for (const ChainConv& c : lv.block) {
            if (c.transposed) return nullptr;
            lp.block.push_back(make_step(c, B, h, w, src, act, act));
            src = &lp.block.back().dst_md;
            h = lp.block.back().ho, w = lp.block.back().wo;
        }
        const int64_t co = lv.block.back().co;
        const ChainConv& d = lv.deblock;
        lp.h = h, lp.w = w;
        if (!d.transposed || d.k != d.stride || d.pad != 0 || h * d.k != Ho || w * d.k != Wo) return nullptr;
        lp.block_nchw = memory::desc({B, co, h, w}, dt::f32, tag::nchw);
        lp.to_block_out = make_reorder(lp.block.back().dst_md, lp.block_nchw);
        const int64_t kk = int64_t(d.k) * d.k;
        lp.group = deblock_group_size(d, B, h, w);
        if (!lp.group) return nullptr;
        ChainConv up;
        up.ci = co, up.co = lp.group * kk, up.k = 1, up.relu = d.relu;
        lp.up = make_step(up, B, h, w, src, act, dt::f32);
        if (lp.up.dst_md == memory::desc({B, up.co, h, w}, dt::f32, tag::nChw16c)) lp.cbs = 16;
        if (lp.up.dst_md == memory::desc({B, up.co, h, w}, dt::f32, tag::nhwc)) lp.cbs = up.co;
        if (!lp.cbs) return nullptr;
        plan->levels.push_back(std::move(lp));
        src = &plan->levels.back().block.back().dst_md;  // the stored copy (lp moved)
    }
    const memory::desc& first = plan->levels[0].block[0].src_md;
    if (first != plan->x_user) plan->x_reorder = make_reorder(plan->x_user, first);
    for (const LevelPlan& lp : plan->levels) {
        for (const Step& s : lp.block) plan->scratch_bytes = std::max(plan->scratch_bytes, s.scratch_md.get_size());
        plan->scratch_bytes = std::max(plan->scratch_bytes, lp.up.scratch_md.get_size());
    }
    return plan;
}

void push_conv_key(std::vector<int64_t>& k, const ChainConv& c) {
    k.insert(k.end(), {int64_t(c.transposed), c.ci, c.co, c.k, c.stride, c.pad, int64_t(c.relu)});
}

PlanCache<Plan>& plans() {
    static auto* c = new PlanCache<Plan>();  // never destroyed (static order)
    return *c;
}

// The plan for this chain, created on first use; nullptr when oneDNN cannot run it.
Plan* get_plan(int64_t B, int64_t C, int64_t H, int64_t W, const std::vector<ChainLevel>& levels, int64_t Ctot,
               int64_t Ho, int64_t Wo, bool bf16) {
    std::vector<int64_t> key{B, C, H, W, Ctot, Ho, Wo, int64_t(bf16)};
    for (const ChainLevel& lv : levels) {
        key.push_back(int64_t(lv.block.size()));
        for (const ChainConv& c : lv.block) push_conv_key(key, c);
        push_conv_key(key, lv.deblock);
        key.push_back(lv.out_c0);
    }
    return plans().get(key, [&] { return make_plan(B, C, H, W, levels, Ctot, Ho, Wo, bf16); });
}

// min and max of p[0, n): exact, so the same for any thread count.
void range_of(const float* p, int64_t n, float* lo, float* hi) {
    float a = n ? p[0] : 0.f, b = a;
#pragma omp parallel for reduction(min : a) reduction(max : b) schedule(static)
    for (int64_t i = 0; i < n; ++i) a = std::min(a, p[i]), b = std::max(b, p[i]);
    *lo = a, *hi = b;
}

// Run one (non-transposed) conv: src (step.src_md) -> a new buffer in step.dst_md, returned.
std::shared_ptr<uint8_t> run_step(const Step& s, const ChainConv& c, const memory& src, uint8_t* scratch,
                                  dnnl::stream& st) {
    std::shared_ptr<uint8_t> wscaled, wbuf, dbuf = allocate_storage(s.dst_md.get_size());
    const float* w = c.w;
    if (c.w_scale) {  // w (co, ci, k, k) * scale[co]
        wscaled = allocate_storage(s.w_user.get_size());
        float* d = reinterpret_cast<float*>(wscaled.get());
        const int64_t per_out = c.ci * c.k * c.k;
#pragma omp parallel for schedule(static)
        for (int64_t o = 0; o < c.co; ++o)
            for (int64_t t = 0; t < per_out; ++t) d[o * per_out + t] = c.w[o * per_out + t] * c.w_scale[o];
        w = d;
    }
    memory wu(s.w_user, cpu_engine(), const_cast<float*>(w));
    memory wm = wu;
    if (s.w_md != s.w_user) {
        wbuf = allocate_storage(s.w_md.get_size());
        wm = memory(s.w_md, cpu_engine(), wbuf.get());
        s.w_reorder.execute(st, wu, wm);
        st.wait();
        wscaled.reset();
    }
    memory dm(s.dst_md, cpu_engine(), dbuf.get());
    s.prim.execute(st, {{DNNL_ARG_SRC, src},
                        {DNNL_ARG_WEIGHTS, wm},
                        {DNNL_ARG_BIAS, memory(s.b_md, cpu_engine(), const_cast<float*>(c.b))},
                        {DNNL_ARG_DST, dm},
                        {DNNL_ARG_SCRATCHPAD, memory(s.scratch_md, cpu_engine(), scratch)}});
    st.wait();
    return dbuf;
}

}  // namespace

int64_t deblock_group_size(const ChainConv& d, int64_t B, int64_t h, int64_t w) {
    const int64_t kk = int64_t(d.k) * d.k;
    // The largest group of whole 16-channel blocks, <= 256 conv channels and <= 8 MiB of result.
    const int64_t max_c = std::max<int64_t>(16, std::min<int64_t>(256, (int64_t(1) << 21) / (B * h * w)));
    for (int64_t g = d.co; g >= 1; --g)
        if (d.co % g == 0 && g * kk <= max_c && (g * kk) % 16 == 0) return g;
    return 0;
}

// A transposed conv with k = stride and no padding maps each input pixel to its own k x k output
// patch, so output channels [o0, o0 + g) are a 1x1 conv with g k k channels c = o k k + a k + b:
// weight Wc[c][ci] = W[ci][o0 + o][a][b] * scale[o0 + o] (W the PyTorch (ci, co, k, k) weight) and
// bias bc[c] = bias[o0 + o]. Fills wc (g k k, ci) and bc (g k k).
void deblock_group_weights(const ChainConv& d, int64_t o0, int64_t g, float* wc, float* bc) {
    const int64_t kk = int64_t(d.k) * d.k;
#pragma omp parallel for schedule(static)
    for (int64_t c = 0; c < g * kk; ++c) {
        const int64_t o = o0 + c / kk, ab = c % kk;
        const float sc = d.w_scale ? d.w_scale[o] : 1.f;
        for (int64_t i = 0; i < d.ci; ++i) wc[c * d.ci + i] = d.w[(i * d.co + o) * kk + ab] * sc;
        bc[c] = d.b[o];
    }
}

// The 1x1 conv's result R (B, gkk / cbs, hw, cbs) (cbs = 16: nChw16c, cbs = gkk: nhwc) ->
// y[b, o0 + o, k i + a, k j + b'] for channel c = o k k + a k + b' of pixel (i, j): the un-blocking
// and the patch shuffle in one pass, over tiles of 16 KiB of R.
void scatter_patches(const float* R, int64_t B, int64_t gkk, int64_t cbs, int64_t h, int64_t w, int k, float* y,
                     int64_t y_bs) {
    const int64_t CB = gkk / cbs, hw = h * w, kk = int64_t(k) * k, Wo = w * k, HWo = hw * kk;
    const int64_t tile = std::max<int64_t>(16, 4096 / cbs), tiles = (hw + tile - 1) / tile;
    const int64_t run = cbs % k == 0 ? k : 1;  // k consecutive channels (b' = 0 .. k-1) = k row neighbours
#pragma omp parallel for collapse(2) schedule(static)
    for (int64_t bc = 0; bc < B * CB; ++bc)
        for (int64_t t = 0; t < tiles; ++t) {
            const int64_t bi = bc / CB, cb = bc % CB, p0 = t * tile, p1 = std::min(hw, p0 + tile);
            const float* src = R + bc * hw * cbs;
            for (int64_t l = 0; l < cbs; l += run) {
                const int64_t c = cb * cbs + l, o = c / kk, a = (c % kk) / k, b = c % k;
                int64_t i = p0 / w, j = p0 % w;  // no division per element
                float* row = y + bi * y_bs + o * HWo + a * Wo + b + i * k * Wo;
                for (int64_t p = p0; p < p1; ++p) {
                    for (int64_t e = 0; e < run; ++e) row[j * k + e] = src[p * cbs + l + e];
                    if (++j == w) j = 0, row += k * Wo;
                }
            }
        }
}

bool conv_chain_forward_onednn(int64_t B, int64_t C, int64_t H, int64_t W, const float* x,
                               const std::vector<ChainLevel>& levels, int64_t Ctot, int64_t Ho, int64_t Wo,
                               ChainOutput* result, bool bf16, ChainStats* stats) {
    if (levels.empty()) return false;
    Plan* p = get_plan(B, C, H, W, levels, Ctot, Ho, Wo, bf16);
    if (!p) return false;
    std::lock_guard<std::mutex> lock(p->mu);
    dnnl::stream st(cpu_engine());
    std::shared_ptr<uint8_t> scratch = allocate_storage(p->scratch_bytes);
    // The level input in the first layer's layout: x itself or its reorder.
    std::shared_ptr<uint8_t> cur;
    memory xm(p->x_user, cpu_engine(), const_cast<float*>(x));
    memory src = xm;
    if (p->levels[0].block[0].src_md != p->x_user) {
        cur = allocate_storage(p->levels[0].block[0].src_md.get_size());
        src = memory(p->levels[0].block[0].src_md, cpu_engine(), cur.get());
        p->x_reorder.execute(st, xm, src);
    }
    if (stats) {
        stats->act_max.assign(1, 0.f);
        range_of(x, B * C * H * W, &stats->input_min, &stats->act_max[0]);
    }
    ChainOutput r;
    for (size_t i = 0; i < levels.size(); ++i) {
        const LevelPlan& lp = p->levels[i];
        for (size_t j = 0; j < lp.block.size(); ++j) {
            std::shared_ptr<uint8_t> next = run_step(lp.block[j], levels[i].block[j], src, scratch.get(), st);
            cur = std::move(next);  // frees the layer's source (the caller's x is never freed)
            src = memory(lp.block[j].dst_md, cpu_engine(), cur.get());
            if (stats) {  // the padded channels of a blocked layout are zeros
                float lo = 0.f, hi = 0.f;
                range_of(reinterpret_cast<const float*>(cur.get()), int64_t(lp.block[j].dst_md.get_size() / 4), &lo, &hi);
                stats->act_max.push_back(std::max(std::abs(lo), hi));
            }
        }
        r.block_out.push_back(allocate_storage(lp.block_nchw.get_size()));
        memory bo(lp.block_nchw, cpu_engine(), r.block_out.back().get());
        lp.to_block_out.execute(st, src, bo);
        st.wait();
        if (!r.out) r.out = allocate_storage(size_t(B * Ctot * Ho * Wo) * sizeof(float));  // as late as possible
        const ChainConv& d = levels[i].deblock;
        const int64_t g = lp.group, gkk = g * d.k * d.k;
        std::shared_ptr<uint8_t> wc = allocate_storage(size_t(gkk * d.ci) * sizeof(float));
        std::shared_ptr<uint8_t> bc = allocate_storage(size_t(gkk) * sizeof(float));
        for (int64_t o0 = 0; o0 < d.co; o0 += g) {
            ChainConv up;  // this group's 1x1 conv
            up.ci = d.ci, up.co = gkk, up.relu = d.relu;
            up.w = reinterpret_cast<float*>(wc.get()), up.b = reinterpret_cast<float*>(bc.get());
            deblock_group_weights(d, o0, g, reinterpret_cast<float*>(wc.get()), reinterpret_cast<float*>(bc.get()));
            std::shared_ptr<uint8_t> R = run_step(lp.up, up, src, scratch.get(), st);
            float* slice = reinterpret_cast<float*>(r.out.get()) + (levels[i].out_c0 + o0) * Ho * Wo;
            scatter_patches(reinterpret_cast<const float*>(R.get()), B, gkk, lp.cbs, lp.h, lp.w, d.k, slice,
                            Ctot * Ho * Wo);
        }
    }
    *result = std::move(r);
    return true;
}

int conv_chain_onednn_plan_count() { return plans().count(); }

}  // namespace lsf::kernels
#endif
