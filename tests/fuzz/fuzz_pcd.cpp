// libFuzzer target: PCD v0.7 (ascii / binary).
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    try {
        lsf::PointCloud pc = lsf::parse_pcd(data, size, "fuzz.pcd");
        check_cloud(pc);
        LSF_FUZZ_REQUIRE(pc.dim == 4);
    } catch (const lsf::Error&) {
    }
    return 0;
}
