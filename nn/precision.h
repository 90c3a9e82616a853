// The arithmetic of an inference forward (docs/performance.md, "bf16 inference"): f32 everywhere
// (the default), or bf16 weights and activations through the dense 2-D stages with f32
// accumulation. The same enum is the training arithmetic (OPTIMIZATION.PRECISION, docs/performance.md,
// "bf16 training"): bf16 runs the BEV blocks' training chains in bf16 mixed precision, with f32
// weights, gradients and optimizer; set separately from the inference precision.
#pragma once
#include <string>

#include "lib/core/check.h"

namespace lsf::nn {

// int8 (inference only, docs/performance.md, "int8 inference"): post-training quantisation of the
// same stages, u8 activations and s8 weights with s32 accumulation, from a calibration pass.
enum class Precision { f32, bf16, int8 };

inline const char* precision_name(Precision p) {
    return p == Precision::bf16 ? "bf16" : p == Precision::int8 ? "int8" : "f32";
}

// "f32", "bf16" or "int8" (what --precision takes); anything else is an error naming the value.
inline Precision parse_precision(const std::string& s) {
    if (s == "f32") return Precision::f32;
    if (s == "bf16") return Precision::bf16;
    if (s == "int8") return Precision::int8;
    LSF_FAIL("unknown precision '%s' (expected f32, bf16 or int8)", s.c_str());
}

}  // namespace lsf::nn
