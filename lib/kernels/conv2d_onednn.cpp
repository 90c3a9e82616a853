// oneDNN convolution kernels (see conv2d_onednn.h). One Prims entry per (shape, bias) holds the
// forward, backward-data and backward-weights primitives (the backward ones made on first use), in
// the PlanCache of onednn_engine.h that the chain kernels use too. Every call wraps the user
// pointers, reorders into oneDNN's chosen layouts where they differ and back. An entry's mutex
// serialises its executions (library-managed scratchpads are per primitive).
#include "lib/kernels/conv2d_onednn.h"

#ifdef LSF_WITH_ONEDNN
#include <dnnl.hpp>

#include <mutex>
#include <random>
#include <tuple>
#include <vector>

#include "lib/core/allocator.h"
#include "lib/kernels/onednn_engine.h"
#include "lib/core/check.h"

namespace lsf::kernels {
namespace {

using dnnl::memory;
using tag = memory::format_tag;
using dt = memory::data_type;
using conv_fwd = dnnl::convolution_forward;
using conv_bwd_d = dnnl::convolution_backward_data;
using conv_bwd_w = dnnl::convolution_backward_weights;

struct Prims {
    std::mutex mu;
    memory::desc x_md, w_md, y_md, b_md;  // user layouts: nchw, oihw, nchw, x
    memory::dims strides, pad_l, pad_r;
    bool bias = false;
    conv_fwd::primitive_desc fwd_pd;
    conv_fwd fwd;
    bool have_bwd = false;
    conv_bwd_d::primitive_desc bwd_d_pd;
    conv_bwd_d bwd_d;
    conv_bwd_w::primitive_desc bwd_w_pd;
    conv_bwd_w bwd_w;
    // Reorders between user and oneDNN layouts, created once per (from, to) pair.
    std::vector<std::tuple<memory::desc, memory::desc, dnnl::reorder>> reorders;
    dnnl::reorder& reorder(const memory::desc& from, const memory::desc& to) {
        for (auto& [a, b, r] : reorders)
            if (a == from && b == to) return r;
        reorders.emplace_back(from, to, dnnl::reorder(dnnl::reorder::primitive_desc(cpu_engine(), from, cpu_engine(), to)));
        return std::get<2>(reorders.back());
    }
};

memory::desc any_md(const memory::dims& d) { return memory::desc(d, dt::f32, tag::any); }

void make_forward(Prims& p, const Conv2dShape& s) {
    p.x_md = memory::desc({s.B, s.Ci, s.H, s.W}, dt::f32, tag::nchw);
    p.w_md = memory::desc({s.Co, s.Ci, s.kh, s.kw}, dt::f32, tag::oihw);
    p.y_md = memory::desc({s.B, s.Co, s.Ho, s.Wo}, dt::f32, tag::nchw);
    p.b_md = memory::desc({s.Co}, dt::f32, tag::x);
    p.strides = {s.stride, s.stride};
    p.pad_l = {s.pad, s.pad};
    // Right padding that makes oneDNN's output size equal ours (floor division of the tail).
    p.pad_r = {(s.Ho - 1) * s.stride + s.kh - s.H - s.pad, (s.Wo - 1) * s.stride + s.kw - s.W - s.pad};
    auto xa = any_md(p.x_md.dims()), wa = any_md(p.w_md.dims()), ya = any_md(p.y_md.dims());
    conv_fwd::desc d = p.bias ? conv_fwd::desc(dnnl::prop_kind::forward_training, dnnl::algorithm::convolution_direct,
                                               xa, wa, p.b_md, ya, p.strides, p.pad_l, p.pad_r)
                              : conv_fwd::desc(dnnl::prop_kind::forward_training, dnnl::algorithm::convolution_direct,
                                               xa, wa, ya, p.strides, p.pad_l, p.pad_r);
    p.fwd_pd = conv_fwd::primitive_desc(d, cpu_engine());
    p.fwd = conv_fwd(p.fwd_pd);
}

void make_backward(Prims& p) {
    if (p.have_bwd) return;
    auto xa = any_md(p.x_md.dims()), wa = any_md(p.w_md.dims()), ya = any_md(p.y_md.dims());
    conv_bwd_d::desc dd(dnnl::algorithm::convolution_direct, xa, wa, ya, p.strides, p.pad_l, p.pad_r);
    p.bwd_d_pd = conv_bwd_d::primitive_desc(dd, cpu_engine(), p.fwd_pd);
    p.bwd_d = conv_bwd_d(p.bwd_d_pd);
    conv_bwd_w::desc wd = p.bias ? conv_bwd_w::desc(dnnl::algorithm::convolution_direct, xa, wa, p.b_md, ya,
                                                    p.strides, p.pad_l, p.pad_r)
                                 : conv_bwd_w::desc(dnnl::algorithm::convolution_direct, xa, wa, ya, p.strides,
                                                    p.pad_l, p.pad_r);
    p.bwd_w_pd = conv_bwd_w::primitive_desc(wd, cpu_engine(), p.fwd_pd);
    p.bwd_w = conv_bwd_w(p.bwd_w_pd);
    p.have_bwd = true;
}

PlanCache<Prims>& cache() {
    static auto* c = new PlanCache<Prims>();  // never destroyed (static order)
    return *c;
}

// The entry for (s, bias), created on first use; nullptr when oneDNN has no primitive for it.
Prims* get_prims(const Conv2dShape& s, bool bias) {
    return cache().get({s.B, s.Ci, s.H, s.W, s.Co, s.kh, s.kw, s.stride, s.pad, int64_t(bias)}, [&] {
        auto p = std::make_unique<Prims>();
        p->bias = bias;
        make_forward(*p, s);  // dnnl::error: cached as "no primitive"
        return p;
    });
}

// A memory in layout `want` holding the user buffer: the buffer itself, or a reorder into scratch.
memory as_layout(Prims& p, const memory::desc& user, const float* ptr, const memory::desc& want, dnnl::stream& st,
                 std::shared_ptr<uint8_t>& scratch) {
    memory um(user, cpu_engine(), const_cast<float*>(ptr));
    if (user == want) return um;
    scratch = allocate_storage(want.get_size());
    memory m(want, cpu_engine(), scratch.get());
    p.reorder(user, want).execute(st, um, m);
    return m;
}

// A memory in layout `want` to be written, backed by the user buffer when the layouts agree.
memory out_layout(const memory::desc& user, float* ptr, const memory::desc& want, std::shared_ptr<uint8_t>& scratch) {
    if (user == want) return memory(user, cpu_engine(), ptr);
    scratch = allocate_storage(want.get_size());
    return memory(want, cpu_engine(), scratch.get());
}

// Copy a result back into the user buffer when it was computed in another layout.
void to_user(Prims& p, memory& m, const memory::desc& user, float* ptr, dnnl::stream& st) {
    if (m.get_data_handle() == ptr) return;
    memory um(user, cpu_engine(), ptr);
    p.reorder(m.get_desc(), user).execute(st, m, um);
}

}  // namespace

bool conv2d_fwd_onednn(const Conv2dShape& s, const float* x, const float* w, const float* b, float* y,
                       std::shared_ptr<uint8_t>* keep_src) {
    Prims* p = get_prims(s, b != nullptr);
    if (!p) return false;
    std::lock_guard<std::mutex> lock(p->mu);
    dnnl::stream st(cpu_engine());
    std::shared_ptr<uint8_t> kx, kw, ky;
    memory xm = as_layout(*p, p->x_md, x, p->fwd_pd.src_desc(), st, kx);
    memory wm = as_layout(*p, p->w_md, w, p->fwd_pd.weights_desc(), st, kw);
    memory ym = out_layout(p->y_md, y, p->fwd_pd.dst_desc(), ky);
    std::unordered_map<int, memory> args{{DNNL_ARG_SRC, xm}, {DNNL_ARG_WEIGHTS, wm}, {DNNL_ARG_DST, ym}};
    if (b) args.insert({DNNL_ARG_BIAS, memory(p->b_md, cpu_engine(), const_cast<float*>(b))});
    p->fwd.execute(st, args);
    to_user(*p, ym, p->y_md, y, st);
    st.wait();
    if (keep_src) *keep_src = kx;
    return true;
}

bool conv2d_bwd_onednn(const Conv2dShape& s, const float* x, const float* w, const float* dy, float* dx, float* dw,
                       float* db, const uint8_t* x_kept) {
    Prims* p = get_prims(s, db != nullptr);
    if (!p) return false;
    std::lock_guard<std::mutex> lock(p->mu);
    try {
        make_backward(*p);
    } catch (const dnnl::error&) {
        return false;
    }
    dnnl::stream st(cpu_engine());
    std::shared_ptr<uint8_t> kg, kg2, kw, kx, kdx, kdw;
    if (dx) {
        memory gm = as_layout(*p, p->y_md, dy, p->bwd_d_pd.diff_dst_desc(), st, kg);
        memory wm = as_layout(*p, p->w_md, w, p->bwd_d_pd.weights_desc(), st, kw);
        memory dxm = out_layout(p->x_md, dx, p->bwd_d_pd.diff_src_desc(), kdx);
        p->bwd_d.execute(st, {{DNNL_ARG_DIFF_DST, gm}, {DNNL_ARG_WEIGHTS, wm}, {DNNL_ARG_DIFF_SRC, dxm}});
        to_user(*p, dxm, p->x_md, dx, st);
    }
    if (dw) {
        // Reuse the reordered dy when both passes want the same layout.
        const memory::desc& want = p->bwd_w_pd.diff_dst_desc();
        memory gm = (dx && kg && want == p->bwd_d_pd.diff_dst_desc()) ? memory(want, cpu_engine(), kg.get())
                                                                    : as_layout(*p, p->y_md, dy, want, st, kg2);
        const memory::desc& want_x = p->bwd_w_pd.src_desc();
        memory xm = (x_kept && want_x == p->fwd_pd.src_desc())
                        ? memory(want_x, cpu_engine(), const_cast<uint8_t*>(x_kept))
                        : as_layout(*p, p->x_md, x, want_x, st, kx);
        memory dwm = out_layout(p->w_md, dw, p->bwd_w_pd.diff_weights_desc(), kdw);
        std::unordered_map<int, memory> args{{DNNL_ARG_DIFF_DST, gm}, {DNNL_ARG_SRC, xm}, {DNNL_ARG_DIFF_WEIGHTS, dwm}};
        if (db) args.insert({DNNL_ARG_DIFF_BIAS, memory(p->b_md, cpu_engine(), db)});
        p->bwd_w.execute(st, args);
        to_user(*p, dwm, p->w_md, dw, st);
    }
    st.wait();
    return true;
}

bool conv2d_bwd_data_onednn(const Conv2dShape& s, const float* dy, const float* w, float* dx) {
    return conv2d_bwd_onednn(s, nullptr, w, dy, dx, nullptr, nullptr, nullptr);
}

bool conv2d_bwd_weights_onednn(const Conv2dShape& s, const float* x, const float* dy, float* dw, float* db) {
    return conv2d_bwd_onednn(s, x, nullptr, dy, nullptr, dw, db, nullptr);
}

int conv2d_onednn_cache_size() { return cache().count(); }

// ---- the benchmark baseline ----
struct Conv2dOnednnDirect::Impl {
    Prims p;
    dnnl::stream st{cpu_engine()};
    memory x, w, w_d, b, y, dx, dw, db, dy_d, dy_w, x_w;  // each in its primitive's layout
};

namespace {
memory random_memory(const memory::desc& md, uint64_t seed) {
    memory m(md, cpu_engine());
    float* f = static_cast<float*>(m.get_data_handle());
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> u(-1.f, 1.f);
    for (size_t i = 0; i < md.get_size() / sizeof(float); ++i) f[i] = u(rng);
    return m;
}
}  // namespace

Conv2dOnednnDirect::Conv2dOnednnDirect(const Conv2dShape& s, bool bias) : impl_(new Impl) {
    Impl& m = *impl_;
    m.p.bias = bias;
    make_forward(m.p, s);
    make_backward(m.p);
    m.x = random_memory(m.p.fwd_pd.src_desc(), 1);
    m.w = random_memory(m.p.fwd_pd.weights_desc(), 2);
    m.w_d = m.p.bwd_d_pd.weights_desc() == m.p.fwd_pd.weights_desc() ? m.w
                                                                       : random_memory(m.p.bwd_d_pd.weights_desc(), 2);
    m.b = random_memory(m.p.b_md, 3);
    m.y = random_memory(m.p.fwd_pd.dst_desc(), 4);
    m.dy_d = random_memory(m.p.bwd_d_pd.diff_dst_desc(), 5);
    m.dy_w = m.p.bwd_w_pd.diff_dst_desc() == m.p.bwd_d_pd.diff_dst_desc() ? m.dy_d
                                                                          : random_memory(m.p.bwd_w_pd.diff_dst_desc(), 5);
    m.x_w = m.p.bwd_w_pd.src_desc() == m.p.fwd_pd.src_desc() ? m.x : random_memory(m.p.bwd_w_pd.src_desc(), 1);
    m.dx = random_memory(m.p.bwd_d_pd.diff_src_desc(), 6);
    m.dw = random_memory(m.p.bwd_w_pd.diff_weights_desc(), 7);
    m.db = random_memory(m.p.b_md, 8);
}

Conv2dOnednnDirect::~Conv2dOnednnDirect() = default;

void Conv2dOnednnDirect::forward() {
    Impl& m = *impl_;
    std::unordered_map<int, memory> args{{DNNL_ARG_SRC, m.x}, {DNNL_ARG_WEIGHTS, m.w}, {DNNL_ARG_DST, m.y}};
    if (m.p.bias) args.insert({DNNL_ARG_BIAS, m.b});
    m.p.fwd.execute(m.st, args);
    m.st.wait();
}

void Conv2dOnednnDirect::backward() {
    Impl& m = *impl_;
    m.p.bwd_d.execute(m.st, {{DNNL_ARG_DIFF_DST, m.dy_d}, {DNNL_ARG_WEIGHTS, m.w_d}, {DNNL_ARG_DIFF_SRC, m.dx}});
    std::unordered_map<int, memory> args{{DNNL_ARG_DIFF_DST, m.dy_w}, {DNNL_ARG_SRC, m.x_w}, {DNNL_ARG_DIFF_WEIGHTS, m.dw}};
    if (m.p.bias) args.insert({DNNL_ARG_DIFF_BIAS, m.db});
    m.p.bwd_w.execute(m.st, args);
    m.st.wait();
}

const char* Conv2dOnednnDirect::impl_name() const { return impl_->p.fwd_pd.impl_info_str(); }

}  // namespace lsf::kernels
#endif
