// CPU features detected at run time with cpuid (the bf16 inference path needs AVX512-BF16:
// docs/performance.md, "bf16 inference"). LSF_FORCE_NO_BF16=1 in the environment makes
// cpu_has_avx512_bf16() answer false, so the error path can be tested on any machine.
#pragma once
#include <string>

namespace lsf {

// AVX-512 F/BW/VL with the OS saving zmm state (XCR0), and AVX512_BF16 (cpuid leaf 7, sub-leaf 1,
// EAX bit 5: vcvtne2ps2bf16, vdpbf16ps). False when LSF_FORCE_NO_BF16=1.
bool cpu_has_avx512_bf16();
// Throws lsf::Error naming the missing feature and `what` needs it ("" when it is there).
void require_avx512_bf16(const std::string& what);

}  // namespace lsf
