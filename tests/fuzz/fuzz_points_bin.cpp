// libFuzzer target: raw float32 point files (KITTI .bin); the first byte picks the dimension 3..10.
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size == 0) return 0;
    int dim = 3 + data[0] % 8;
    try {
        check_cloud(lsf::parse_points_bin(data + 1, size - 1, dim, "fuzz.bin"));
    } catch (const lsf::Error&) {
    }
    return 0;
}
