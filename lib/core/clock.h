// The project's one wall-clock reading: seconds on std::chrono::steady_clock (monotonic, arbitrary
// origin), for stage timings (detectors' StageTimer), kernel-map build phases and the benchmarks.
// Differences of two readings are what is meaningful.
#pragma once
#include <chrono>

namespace lsf {

inline double now_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace lsf
