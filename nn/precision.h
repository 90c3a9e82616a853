// The arithmetic of an inference forward (docs/performance.md, "bf16 inference"): f32 everywhere
// (the default), or bf16 weights and activations through the dense 2-D stages with f32
// accumulation. The same enum is the training arithmetic (OPTIMIZATION.PRECISION, docs/performance.md,
// "bf16 training"): bf16 runs the BEV blocks' training chains in bf16 mixed precision, with f32
// weights, gradients and optimizer; set separately from the inference precision.
#pragma once
#include <string>

#include "lib/core/check.h"
#include "lib/core/cpu_features.h"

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

// Throws lsf::Error when this CPU or build cannot run p: bf16 needs AVX512_BF16, int8 AVX512_VNNI
// (lib/core/cpu_features.h), both a build with oneDNN. `what` names the setting that asked for it.
// The commands call it before reading any input (so they exit 2 at once); the detectors again for
// embedders.
inline void require_precision(Precision p, const std::string& what) {
    if (p == Precision::f32) return;
    if (p == Precision::bf16) require_avx512_bf16(what);
    if (p == Precision::int8) require_avx512_vnni(what);
#ifndef LSF_WITH_ONEDNN
    LSF_FAIL("%s needs oneDNN (this build has LSF_WITH_ONEDNN=OFF)", what.c_str());
#endif
}

}  // namespace lsf::nn
