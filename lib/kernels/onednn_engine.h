// The one oneDNN CPU engine every kernel in lib/kernels uses (an inline function's static: one
// object per process, created on first use), and the pieces the chain kernels share: reorder
// creation, the blocked activation layout, and a per-shape plan cache. Only for files built with
// LSF_WITH_ONEDNN.
#pragma once
#include <dnnl.hpp>

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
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

// Plans (primitives + layouts for one shape) keyed by a vector of integers, created on first use by
// make(), which returns nullptr or throws dnnl::error when oneDNN cannot run the shape; that
// answer is cached too. Thread-safe; plans live as long as the cache (make it a leaked static).
template <class Plan> class PlanCache {
public:
    template <class Make> Plan* get(const std::vector<int64_t>& key, Make make) {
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
