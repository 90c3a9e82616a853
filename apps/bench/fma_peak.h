// FMA peak calibration of every `lsf bench` command (bench ops, sparse, detector;
// docs/performance.md): every OpenMP thread runs 10 independent fused multiply-add chains on
// full-width registers (zmm with AVX-512, ymm with AVX2/FMA, else scalar) for about `seconds`, and
// the aggregate GFLOP/s is returned. Benchmarks measure it at the start and the end of a run (a
// drift says the machine's load changed) and report throughput as a share of it.
#pragma once

namespace lsf::bench {

double fma_peak_gflops(double seconds);
const char* fma_peak_isa();  // "avx512f zmm", "avx2 ymm" or "scalar"
// The bf16 dot-product peak the bf16 inference path is reported against: every OpenMP thread runs
// 12 independent vdpbf16ps chains on zmm registers (32 bf16 products summed into 16 f32 lanes per
// instruction = 64 FLOP) for about `seconds`; 0 when the CPU lacks AVX512_BF16.
double bf16_dot_peak_gflops(double seconds);
// The int8 dot-product peak the int8 inference path is reported against: 12 independent vpdpbusd
// chains per thread (64 u8 x s8 multiply-adds = 128 OP per instruction), in GOP/s; 0 without
// AVX512_VNNI.
double vnni_dot_peak_gops(double seconds);

}  // namespace lsf::bench
