// FMA peak calibration (docs/performance.md): every OpenMP thread runs 10 independent fused multiply-add
// chains on full-width registers (zmm with AVX-512, ymm with AVX2/FMA, else scalar) for about
// `seconds`, and the aggregate GFLOP/s is returned. Benchmarks report their throughput as a share
// of this number measured in the same run.
#pragma once

namespace lsf::kernels {

double fma_peak_gflops(double seconds);
const char* fma_peak_isa();  // "avx512f zmm", "avx2 ymm" or "scalar"

}  // namespace lsf::kernels
