// The one oneDNN CPU engine every kernel in lib/kernels uses (an inline function's static: one
// object per process, created on first use), and the pieces the chain kernels share: reorder
// creation, the blocked activation layout, and a per-shape plan cache. Only for files built with
// LSF_WITH_ONEDNN.
#pragma once
#include <dnnl.hpp>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace lsf::kernels {

inline dnnl::engine& cpu_engine() {
    static dnnl::engine e(dnnl::engine::kind::cpu, 0);
    return e;
}

inline dnnl::reorder make_reorder(const dnnl::memory::desc& from, const dnnl::memory::desc& to) {
    return dnnl::reorder(dnnl::reorder::primitive_desc(cpu_engine(), from, cpu_engine(), to));
}

// An activation layout: nChw16c when the channels fill whole 16-float blocks, else format `any`
// (the primitive's pick). With `any`, forward_inference would pick nhwc and brgconv; nChw16c takes
// jit:avx512_core, the training kernels' layout, which was not slower in the same runs.
// The same layouts for bf16 activations (the bf16 chain: jit_bf16:avx512_core_bf16 kernels).
inline dnnl::memory::desc blocked_act_md(int64_t B, int64_t c, int64_t h, int64_t w,
                                         dnnl::memory::data_type dt = dnnl::memory::data_type::f32) {
    using tag = dnnl::memory::format_tag;
    return dnnl::memory::desc({B, c, h, w}, dt, c % 16 == 0 ? tag::nChw16c : tag::any);
}

// The output size and paddings of a k x k convolution with stride st and padding p on an h x w input
// (the bottom / right padding is what the floor of the output size leaves of p).
struct ConvGeometry {
    int64_t ho = 0, wo = 0;
    dnnl::memory::dims strides, pad_l, pad_r;
};
inline ConvGeometry conv_geometry(int64_t h, int64_t w, int64_t k, int64_t st, int64_t p) {
    ConvGeometry g;
    g.ho = (h + 2 * p - k) / st + 1, g.wo = (w + 2 * p - k) / st + 1;
    g.strides = {st, st}, g.pad_l = {p, p};
    g.pad_r = {(g.ho - 1) * st + k - h - p, (g.wo - 1) * st + k - w - p};
    return g;
}

// The forward_inference convolution the chains run: `attr` (e.g. holding output scales) plus a user
// scratchpad and, with relu, ReLU as an eltwise post-op. refuse_ref: throw dnnl::error (`what`) when
// oneDNN would run its reference loops (the bf16 and int8 chains never use those).
inline dnnl::convolution_forward::primitive_desc conv_inference_pd(const dnnl::memory::desc& src,
                                                                   const dnnl::memory::desc& wei,
                                                                   const dnnl::memory::desc& bias,
                                                                   const dnnl::memory::desc& dst, const ConvGeometry& g,
                                                                   bool relu, dnnl::primitive_attr attr,
                                                                   const char* refuse_ref = nullptr) {
    attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
    if (relu) {
        dnnl::post_ops po;
        po.append_eltwise(1.f, dnnl::algorithm::eltwise_relu, 0.f, 0.f);
        attr.set_post_ops(po);
    }
    dnnl::convolution_forward::desc d(dnnl::prop_kind::forward_inference, dnnl::algorithm::convolution_direct, src,
                                      wei, bias, dst, g.strides, g.pad_l, g.pad_r);
    dnnl::convolution_forward::primitive_desc pd(d, attr, cpu_engine());
    if (refuse_ref && std::string(pd.impl_info_str()).rfind("ref", 0) == 0)
        throw dnnl::error(dnnl_unimplemented, refuse_ref);
    return pd;
}

// The OpenMP thread count a oneDNN primitive created now will use: a primitive keeps the count it
// was created with (its work split), so a cache key must hold it, or a primitive made at one thread
// runs on one thread after omp_set_num_threads(2).
inline int64_t primitive_threads() {
#ifdef _OPENMP
    return omp_get_max_threads();
#else
    return 1;
#endif
}

// Plans (primitives + layouts for one shape) keyed by a vector of integers and the thread count
// (primitive_threads), created on first use by make(), which returns nullptr or throws dnnl::error
// when oneDNN cannot run the shape; that answer is cached too. Thread-safe; plans live as long as
// the cache (make it a leaked static).
template <class Plan> class PlanCache {
public:
    template <class Make> Plan* get(std::vector<int64_t> key, Make make) {
        key.push_back(primitive_threads());
        std::lock_guard<std::mutex> lock(mu_);
        auto it = plans_.find(key);
        if (it != plans_.end()) return it->second.get();
        std::unique_ptr<Plan> p;
        try {
            p = make();
        } catch (const dnnl::error&) {
            p.reset();
        }
        return (plans_[key] = std::move(p)).get();
    }
    int count() const {  // plans created (shapes oneDNN could not run are not counted)
        std::lock_guard<std::mutex> lock(mu_);
        int n = 0;
        for (const auto& kv : plans_) n += kv.second != nullptr;
        return n;
    }

private:
    mutable std::mutex mu_;
    std::map<std::vector<int64_t>, std::unique_ptr<Plan>> plans_;
};

}  // namespace lsf::kernels
