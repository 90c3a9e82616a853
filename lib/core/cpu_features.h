// CPU features detected at run time with cpuid (the bf16 inference path needs AVX512-BF16:
// docs/performance.md, "bf16 inference"; the int8 one AVX512-VNNI: "int8 inference").
// LSF_FORCE_NO_BF16=1 / LSF_FORCE_NO_VNNI=1 in the environment make cpu_has_avx512_bf16() /
// cpu_has_avx512_vnni() answer false, so the error paths can be tested on any machine.
#pragma once
#include <string>

namespace lsf {

// AVX-512 F/BW/VL with the OS saving zmm state (XCR0), and AVX512_BF16 (cpuid leaf 7, sub-leaf 1,
// EAX bit 5: vcvtne2ps2bf16, vdpbf16ps). False when LSF_FORCE_NO_BF16=1.
bool cpu_has_avx512_bf16();
// Throws lsf::Error naming the missing feature and `what` needs it ("" when it is there).
void require_avx512_bf16(const std::string& what);

// AVX-512 F/BW/VL with the OS saving zmm state, and AVX512_VNNI (cpuid leaf 7, sub-leaf 0, ECX
// bit 11: vpdpbusd, u8 x s8 products accumulated in s32). False when LSF_FORCE_NO_VNNI=1.
bool cpu_has_avx512_vnni();
// Throws lsf::Error naming the missing feature and `what` needs it.
void require_avx512_vnni(const std::string& what);

}  // namespace lsf
