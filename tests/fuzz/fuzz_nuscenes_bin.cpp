// libFuzzer target: nuScenes .pcd.bin (N x 5 float32, 5th = ring).
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    try {
        lsf::PointCloud pc = lsf::parse_nuscenes_bin(data, size, "fuzz.pcd.bin");
        check_cloud(pc);
        LSF_FUZZ_REQUIRE(pc.dim == 4 && int64_t(pc.ring.size()) == pc.size());
    } catch (const lsf::Error&) {
    }
    return 0;
}
