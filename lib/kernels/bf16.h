// bfloat16 (the top 16 bits of an IEEE f32: sign, 8 exponent bits, 7 mantissa bits) conversions
// for the bf16 inference path (docs/performance.md, "bf16 inference"). f32 -> bf16 rounds to
// nearest, ties to even, on the dropped 16 bits; NaN stays NaN (quiet bit set, sign kept);
// denormals are rounded like any other value (not flushed). bf16 -> f32 is exact.
// The reference is one scalar function; the fast array conversion (AVX-512F integer arithmetic,
// 16 values per step, dispatched at run time) is tested bit for bit against it (tests/core/test_bf16.cpp).
#pragma once
#include <cstdint>
#include <cstring>

namespace lsf::kernels {

using bf16_t = uint16_t;

inline bf16_t f32_to_bf16_ref(float f) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    if ((u & 0x7fffffffu) > 0x7f800000u) return bf16_t((u >> 16) | 0x0040u);  // NaN: quiet, sign and payload top
    u += 0x7fffu + ((u >> 16) & 1u);  // round to nearest even (overflow carries into the exponent: -> inf)
    return bf16_t(u >> 16);
}

inline float bf16_to_f32(bf16_t h) {
    const uint32_t u = uint32_t(h) << 16;
    float f;
    std::memcpy(&f, &u, 4);
    return f;
}

// n values, the same results as f32_to_bf16_ref; parallel over chunks for large n.
void f32_to_bf16(const float* x, bf16_t* y, int64_t n);
void bf16_to_f32(const bf16_t* x, float* y, int64_t n);

}  // namespace lsf::kernels
