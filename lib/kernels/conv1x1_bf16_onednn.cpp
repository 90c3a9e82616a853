// conv2d_1x1_to_nhwc_bf16: see conv1x1_bf16_onednn.h. One plan per (B, C, HW, O): the matmul
// primitive with src (B, HW, C) strides (C HW, 1, HW) over the bf16 copy of x, weights (1, C, O)
// strides (., 1, C) over the bf16 copy of W, f32 bias (1, 1, O) and f32 dst (B, HW, O). On this
// machine oneDNN 2.6 picks brg:avx512_core_bf16; a 1x1 bf16 convolution writing nhwc was not faster
// (its f32 NCHW -> bf16 nhwc reorder costs as much as the GEMM), and one reading bf16 NCHW is ref:any.
#include "lib/kernels/conv1x1_bf16_onednn.h"

#ifdef LSF_WITH_ONEDNN
#include <dnnl.hpp>

#include <algorithm>
#include <memory>
#include <mutex>
#include <string>

#include "lib/core/allocator.h"
#include "lib/kernels/bf16.h"
#include "lib/kernels/onednn_engine.h"

namespace lsf::kernels {
namespace {

using dnnl::memory;
using dt = memory::data_type;

struct Plan {
    std::mutex mu;
    memory::desc src, wei, bias, dst;
    dnnl::matmul prim;
};

PlanCache<Plan>& plans() {
    static auto* c = new PlanCache<Plan>();  // never destroyed (static order)
    return *c;
}

std::unique_ptr<Plan> make_plan(int64_t B, int64_t C, int64_t HW, int64_t O) {
    auto p = std::make_unique<Plan>();
    p->src = memory::desc({B, HW, C}, dt::bf16, memory::dims{C * HW, 1, HW});
    p->wei = memory::desc({1, C, O}, dt::bf16, memory::dims{C * O, 1, C});
    p->bias = memory::desc({1, 1, O}, dt::f32, memory::dims{O, O, 1});
    p->dst = memory::desc({B, HW, O}, dt::f32, memory::dims{HW * O, O, 1});
    dnnl::matmul::desc d(p->src, p->wei, p->bias, p->dst);
    const dnnl::matmul::primitive_desc pd(d, cpu_engine());
    if (std::string(pd.impl_info_str()).rfind("ref", 0) == 0) return nullptr;  // no JIT kernel: not worth it
    p->prim = dnnl::matmul(pd);
    return p;
}

}  // namespace

bool conv2d_1x1_to_nhwc_bf16(const float* x, const float* w, const float* b, int64_t B, int64_t C, int64_t HW,
                             int64_t O, float* y) {
    Plan* p = plans().get({B, C, HW, O}, [&] { return make_plan(B, C, HW, O); });
    if (!p) return false;
    std::shared_ptr<uint8_t> xb = allocate_storage(size_t(B * C * HW) * 2), wb = allocate_storage(size_t(O * C) * 2);
    std::shared_ptr<uint8_t> zero;
    f32_to_bf16(x, reinterpret_cast<bf16_t*>(xb.get()), B * C * HW);
    f32_to_bf16(w, reinterpret_cast<bf16_t*>(wb.get()), O * C);
    if (!b) {
        zero = allocate_storage(size_t(O) * 4);
        std::fill_n(reinterpret_cast<float*>(zero.get()), O, 0.f);
        b = reinterpret_cast<const float*>(zero.get());
    }
    std::lock_guard<std::mutex> lock(p->mu);
    dnnl::stream st(cpu_engine());
    p->prim.execute(st, {{DNNL_ARG_SRC, memory(p->src, cpu_engine(), xb.get())},
                         {DNNL_ARG_WEIGHTS, memory(p->wei, cpu_engine(), wb.get())},
                         {DNNL_ARG_BIAS, memory(p->bias, cpu_engine(), const_cast<float*>(b))},
                         {DNNL_ARG_DST, memory(p->dst, cpu_engine(), y)}});
    st.wait();
    return true;
}

}  // namespace lsf::kernels
#else
namespace lsf::kernels {
bool conv2d_1x1_to_nhwc_bf16(const float*, const float*, const float*, int64_t, int64_t, int64_t, int64_t, float*) {
    return false;
}
}  // namespace lsf::kernels
#endif
