// The arithmetic of an inference forward (docs/performance.md, "bf16 inference"): f32 everywhere
// (the default), or bf16 weights and activations through the dense 2-D stages with f32
// accumulation. The same enum is the training arithmetic (OPTIMIZATION.PRECISION, docs/performance.md,
// "bf16 training"): bf16 runs the BEV blocks' training chains in bf16 mixed precision, with f32
// weights, gradients and optimizer; set separately from the inference precision.
#pragma once
#include <string>

#include "lib/core/check.h"

namespace lsf::nn {

enum class Precision { f32, bf16 };

inline const char* precision_name(Precision p) { return p == Precision::bf16 ? "bf16" : "f32"; }

// "f32" or "bf16" (what --precision takes); anything else is an error naming the value.
inline Precision parse_precision(const std::string& s) {
    if (s == "f32") return Precision::f32;
    if (s == "bf16") return Precision::bf16;
    LSF_FAIL("unknown precision '%s' (expected f32 or bf16)", s.c_str());
}

}  // namespace lsf::nn
