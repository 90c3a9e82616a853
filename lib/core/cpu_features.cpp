// cpu_features.h: cpuid / xgetbv queries (x86-64 only; other targets have no bf16 path).
#include "lib/core/cpu_features.h"

#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "lib/core/check.h"

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif

namespace lsf {
namespace {

struct Support {
    bool ok = false;
    std::string missing;  // the first missing feature, in /proc/cpuinfo spelling
};

// The AVX-512 base (F/BW/VL, zmm state saved), then the extension `ext` (bf16 or vnni).
enum class Ext { bf16, vnni };

Support probe(Ext ext) {
    Support s;
#if defined(__x86_64__) || defined(__i386__)
    unsigned a = 0, b = 0, c = 0, d = 0;
    if (!__get_cpuid(1, &a, &b, &c, &d) || !(c & (1u << 27))) return s.missing = "osxsave", s;  // OSXSAVE
    uint32_t lo = 0, hi = 0;
    __asm__ volatile("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
    if ((lo & 0xe6) != 0xe6) return s.missing = "avx512 state saved by the OS (XCR0)", s;  // SSE, AVX, opmask, ZMM
    if (__get_cpuid_max(0, nullptr) < 7) return s.missing = "avx512f", s;
    __cpuid_count(7, 0, a, b, c, d);
    if (!(b & (1u << 16))) return s.missing = "avx512f", s;
    if (!(b & (1u << 30))) return s.missing = "avx512bw", s;
    if (!(b & (1u << 31))) return s.missing = "avx512vl", s;
    if (ext == Ext::vnni) {
        if (!(c & (1u << 11))) return s.missing = "avx512_vnni", s;
        s.ok = true;
        return s;
    }
    const unsigned max_sub = a;
    if (max_sub < 1) return s.missing = "avx512_bf16", s;
    __cpuid_count(7, 1, a, b, c, d);
    if (!(a & (1u << 5))) return s.missing = "avx512_bf16", s;
    s.ok = true;
#else
    s.missing = ext == Ext::vnni ? "avx512_vnni (not an x86-64 CPU)" : "avx512_bf16 (not an x86-64 CPU)";
#endif
    return s;
}

const Support& support() {
    static const Support s = probe(Ext::bf16);
    return s;
}

const Support& vnni_support() {
    static const Support s = probe(Ext::vnni);
    return s;
}

bool env_set(const char* name) {
    const char* v = std::getenv(name);
    return v && std::strcmp(v, "") != 0 && std::strcmp(v, "0") != 0;
}

bool forced_off() { return env_set("LSF_FORCE_NO_BF16"); }

}  // namespace

bool cpu_has_avx512_bf16() { return !forced_off() && support().ok; }

void require_avx512_bf16(const std::string& what) {
    if (forced_off())
        LSF_FAIL("%s needs the CPU feature AVX512_BF16 (avx512_bf16), switched off by LSF_FORCE_NO_BF16=1; run "
                 "with --precision f32", what.c_str());
    if (!support().ok)
        LSF_FAIL("%s needs the CPU feature AVX512_BF16; this CPU lacks %s (see /proc/cpuinfo); run with "
                 "--precision f32", what.c_str(), support().missing.c_str());
}

bool cpu_has_avx512_vnni() { return !env_set("LSF_FORCE_NO_VNNI") && vnni_support().ok; }

void require_avx512_vnni(const std::string& what) {
    if (env_set("LSF_FORCE_NO_VNNI"))
        LSF_FAIL("%s needs the CPU feature AVX512_VNNI (avx512_vnni), switched off by LSF_FORCE_NO_VNNI=1; run "
                 "with --precision f32", what.c_str());
    if (!vnni_support().ok)
        LSF_FAIL("%s needs the CPU feature AVX512_VNNI; this CPU lacks %s (see /proc/cpuinfo); run with "
                 "--precision f32", what.c_str(), vnni_support().missing.c_str());
}

}  // namespace lsf
