// Run a block of code with T = float or double according to a runtime dtype:
//   LSF_DISPATCH_FLOAT(x.dtype(), T, { kernel<T>(x.data<T>(), ...); });
#pragma once
#include "lib/core/tensor.h"

#define LSF_DISPATCH_FLOAT(dtype, T, ...)                                                      \
    switch (dtype) {                                                                           \
        case ::lsf::DType::f32: { using T = float; __VA_ARGS__; break; }                       \
        case ::lsf::DType::f64: { using T = double; __VA_ARGS__; break; }                      \
        default: LSF_FAIL("expected an f32 or f64 tensor, got %s", ::lsf::dtype_name(dtype)); \
    }

namespace lsf {
// Both inputs floating and of one dtype (ops do not promote types).
inline void check_float_pair(const Tensor& a, const Tensor& b, const char* op) {
    LSF_CHECK(a.dtype() == b.dtype(), "%s: dtypes differ: %s vs %s", op, a.str().c_str(), b.str().c_str());
    LSF_CHECK(a.dtype() == DType::f32 || a.dtype() == DType::f64, "%s: expected f32 or f64, got %s", op,
              a.str().c_str());
}
}  // namespace lsf
