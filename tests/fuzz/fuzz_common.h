// Shared body of the libFuzzer targets: a reader may throw lsf::Error on bad input and must do
// nothing else (no crash, no hang, no other exception); accepted clouds must be well formed.
#pragma once
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstdio>

#include "lib/core/check.h"
#include "lib/io/point_cloud.h"

#define LSF_FUZZ_REQUIRE(cond)                                                   \
    do {                                                                         \
        if (!(cond)) {                                                           \
            std::fprintf(stderr, "fuzz invariant failed: %s (%s:%d)\n", #cond, __FILE__, __LINE__); \
            std::abort();                                                        \
        }                                                                        \
    } while (0)

inline void check_cloud(const lsf::PointCloud& pc) {
    LSF_FUZZ_REQUIRE(pc.dim >= 3);
    LSF_FUZZ_REQUIRE(pc.size() > 0);
    LSF_FUZZ_REQUIRE(int64_t(pc.data.size()) == pc.size() * pc.dim);
    LSF_FUZZ_REQUIRE(pc.ring.empty() || int64_t(pc.ring.size()) == pc.size());
    for (float v : pc.data) LSF_FUZZ_REQUIRE(std::isfinite(v));
}
