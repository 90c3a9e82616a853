// libFuzzer target: PLY (ascii / binary_little_endian).
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    try {
        lsf::PointCloud pc = lsf::parse_ply(data, size, "fuzz.ply");
        check_cloud(pc);
        LSF_FUZZ_REQUIRE(pc.dim == 4);
    } catch (const lsf::Error&) {
    }
    return 0;
}
