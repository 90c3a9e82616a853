// The one oneDNN CPU engine every kernel in lib/kernels uses (an inline function's static: one
// object per process, created on first use). Only for files built with LSF_WITH_ONEDNN.
#pragma once
#include <dnnl.hpp>

namespace lsf::kernels {

inline dnnl::engine& cpu_engine() {
    static dnnl::engine e(dnnl::engine::kind::cpu, 0);
    return e;
}

}  // namespace lsf::kernels
