// The bf16 pieces of lib/core and lib/kernels (docs/performance.md, "bf16 inference"): the scalar
// round-to-nearest-even reference against hand-made bit patterns, the fast array conversion bit for
// bit against it, the CPU-feature check and its LSF_FORCE_NO_BF16 override, and the bf16 1x1 head
// kernel against the f32 / f64 kernel (tight on bf16-rounded inputs, loose on raw ones).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <vector>

#include "../test_util.h"
#include "lib/core/cpu_features.h"
#include "lib/kernels/bf16.h"
#include "lib/kernels/conv1x1_bf16_onednn.h"
#include "lib/kernels/conv2d_1x1_nhwc.h"

using namespace lsf;
using kernels::bf16_t;

namespace {

float from_bits(uint32_t u) {
    float f;
    std::memcpy(&f, &u, 4);
    return f;
}

// Scoped environment variable.
struct EnvVar {
    std::string name;
    EnvVar(const char* n, const char* v) : name(n) { setenv(n, v, 1); }
    ~EnvVar() { unsetenv(name.c_str()); }
};

}  // namespace

TEST(Bf16, ReferenceRoundsToNearestEven) {
    using kernels::f32_to_bf16_ref;
    EXPECT_EQ(f32_to_bf16_ref(1.0f), 0x3f80);
    EXPECT_EQ(f32_to_bf16_ref(-2.0f), 0xc000);
    EXPECT_EQ(f32_to_bf16_ref(0.0f), 0x0000);
    EXPECT_EQ(f32_to_bf16_ref(-0.0f), 0x8000);
    EXPECT_EQ(f32_to_bf16_ref(from_bits(0x3f808000)), 0x3f80);  // tie, even below: down
    EXPECT_EQ(f32_to_bf16_ref(from_bits(0x3f818000)), 0x3f82);  // tie, odd below: up
    EXPECT_EQ(f32_to_bf16_ref(from_bits(0x3f808001)), 0x3f81);  // just above the tie: up
    EXPECT_EQ(f32_to_bf16_ref(from_bits(0x3f807fff)), 0x3f80);  // just below: down
    EXPECT_EQ(f32_to_bf16_ref(from_bits(0x3fffffff)), 0x4000);  // carries into the exponent
    EXPECT_EQ(f32_to_bf16_ref(std::numeric_limits<float>::max()), 0x7f80);  // rounds to inf
    EXPECT_EQ(f32_to_bf16_ref(std::numeric_limits<float>::infinity()), 0x7f80);
    EXPECT_EQ(f32_to_bf16_ref(-std::numeric_limits<float>::infinity()), 0xff80);
    EXPECT_EQ(f32_to_bf16_ref(from_bits(0x00018000)), 0x0002);  // a denormal tie, odd below: up
    EXPECT_EQ(f32_to_bf16_ref(from_bits(0x00008000)), 0x0000);  // a denormal tie, even below: down
    // NaN stays NaN, quiet, with its sign, also when its payload sits only in the dropped bits.
    for (uint32_t nan : {0x7fc00000u, 0x7f800001u, 0xff800001u, 0x7fa00000u}) {
        const bf16_t h = f32_to_bf16_ref(from_bits(nan));
        EXPECT_TRUE(std::isnan(kernels::bf16_to_f32(h))) << std::hex << nan;
        EXPECT_EQ(h & 0x8000, (nan >> 16) & 0x8000);
        EXPECT_EQ(h & 0x0040, 0x0040);
    }
    // The rounding error of a normal value is at most half a bf16 ulp (2^-8 relative).
    for (float v : {3.14159265f, -1e-20f, 6.02e23f, 0.1f})
        EXPECT_LE(std::abs(kernels::bf16_to_f32(f32_to_bf16_ref(v)) - v), std::ldexp(std::abs(v), -8)) << v;
}

TEST(Bf16, FastConversionEqualsReferenceBitForBit) {
    // Every 997th bit pattern (all exponents, signs, NaN / inf / denormal classes) plus the specials,
    // at a length that leaves a tail after the 16-lane loop and spans several parallel chunks.
    std::vector<float> x;
    for (uint64_t u = 0; u <= 0xffffffffull; u += 997) x.push_back(from_bits(uint32_t(u)));
    for (uint32_t u : {0x00000000u, 0x80000000u, 0x7f800000u, 0xff800000u, 0x7f7fffffu, 0x7fffffffu, 0x3f808000u,
                       0x3f818000u, 0x00008000u, 0x00018000u, 0x7f7f8000u, 0x807fffffu})
        x.push_back(from_bits(u));
    x.push_back(1.5f);
    if (x.size() % 16 == 0) x.push_back(2.5f);  // a tail after the 16-lane loop
    std::vector<bf16_t> fast(x.size());
    kernels::f32_to_bf16(x.data(), fast.data(), int64_t(x.size()));
    size_t bad = 0;
    for (size_t i = 0; i < x.size(); ++i) bad += fast[i] != kernels::f32_to_bf16_ref(x[i]);
    EXPECT_EQ(bad, 0u) << "of " << x.size();
    std::vector<float> back(x.size());
    kernels::bf16_to_f32(fast.data(), back.data(), int64_t(x.size()));
    for (size_t i = 0; i < x.size(); i += 101) {
        const float want = kernels::bf16_to_f32(fast[i]);
        ASSERT_EQ(std::memcmp(&back[i], &want, 4), 0) << i;
    }
}

TEST(Bf16, CpuFeatureCheckAndForcedOff) {
    unsetenv("LSF_FORCE_NO_BF16");
#if defined(__x86_64__)
    // An independent oracle: the compiler's own cpuid probe.
    const bool has = __builtin_cpu_supports("avx512bf16") && __builtin_cpu_supports("avx512bw") &&
                     __builtin_cpu_supports("avx512vl");
    EXPECT_EQ(cpu_has_avx512_bf16(), has);
#endif
    {
        EnvVar off("LSF_FORCE_NO_BF16", "1");
        EXPECT_FALSE(cpu_has_avx512_bf16());
        try {
            require_avx512_bf16("--precision bf16");
            ADD_FAILURE() << "no error with LSF_FORCE_NO_BF16=1";
        } catch (const Error& e) {
            const std::string m = e.what();
            EXPECT_NE(m.find("AVX512_BF16"), std::string::npos) << m;
            EXPECT_NE(m.find("LSF_FORCE_NO_BF16"), std::string::npos) << m;
            EXPECT_NE(m.find("--precision bf16"), std::string::npos) << m;
        }
    }
    {
        EnvVar zero("LSF_FORCE_NO_BF16", "0");  // "0" does not switch it off
        if (cpu_has_avx512_bf16()) EXPECT_NO_THROW(require_avx512_bf16("x"));
        else EXPECT_THROW(require_avx512_bf16("x"), Error);
    }
}

// The head's stacked 1x1 convs in bf16 against the f64 kernel: on bf16-rounded x and W the only
// difference is f32 accumulation (relative 1e-5 of the output scale); on the raw values it is the
// bf16 rounding of x and W (each product off by <= 2^-8 relative: measured ~2e-3 of the scale).
TEST(Bf16, HeadConv1x1EqualsReferenceWithinBf16Tolerance) {
#ifndef LSF_WITH_ONEDNN
    GTEST_SKIP() << "built without oneDNN";
#endif
    if (!cpu_has_avx512_bf16()) GTEST_SKIP() << "no AVX512_BF16 on this CPU";
    const int64_t B = 2, C = 96, HW = 37 * 29, O = 26;
    const Tensor x = test::randn({B, C, HW}, 3, DType::f32), w = test::randn({O, C}, 4, DType::f32, 0.1);
    const Tensor b = test::randn({O}, 5, DType::f32);
    auto rounded = [](const Tensor& t) {  // f64 copy of the bf16-rounded values
        Tensor r = Tensor::empty(t.shape(), DType::f64);
        for (int64_t i = 0; i < t.numel(); ++i)
            r.data<double>()[i] = kernels::bf16_to_f32(kernels::f32_to_bf16_ref(t.data<float>()[i]));
        return r;
    };
    auto ref = [&](const Tensor& xd, const Tensor& wd) {
        const Tensor bd = b.to(DType::f64);
        Tensor y = Tensor::empty({B, HW, O}, DType::f64);
        kernels::conv2d_1x1_to_nhwc<double>(xd.data<double>(), wd.data<double>(), bd.data<double>(), B, C, HW, O,
                                            y.data<double>());
        return y;
    };
    Tensor y = Tensor::empty({B, HW, O}, DType::f32);
    ASSERT_TRUE(kernels::conv2d_1x1_to_nhwc_bf16(x.data<float>(), w.data<float>(), b.data<float>(), B, C, HW, O,
                                                 y.data<float>()));
    const Tensor exact = ref(rounded(x), rounded(w)), f64 = ref(x.to(DType::f64), w.to(DType::f64));
    const double scale = test::max_abs(f64), tight = test::max_abs_diff(y, exact), loose = test::max_abs_diff(y, f64);
    std::printf("[bf16 head 1x1] max |bf16 - ref on rounded inputs| = %.2e, max |bf16 - f64| = %.2e (scale %.2f)\n",
                tight, loose, scale);
    EXPECT_LE(tight, 1e-5 * scale);
    EXPECT_LE(loose, 1e-2 * scale);
    EXPECT_GT(loose, tight) << "the inputs were not rounded to bf16";
}
