// libFuzzer target: KITTI calib/NNNNNN.txt. Accepted matrices must be finite.
#include <string>

#include "lib/io/kitti.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::string text(reinterpret_cast<const char*>(data), size);
    try {
        lsf::KittiCalibFile c = lsf::parse_kitti_calib(text, "fuzz_calib.txt");
        for (double v : c.P2) LSF_FUZZ_REQUIRE(std::isfinite(v));
        for (double v : c.R0_rect) LSF_FUZZ_REQUIRE(std::isfinite(v));
        for (double v : c.Tr_velo_to_cam) LSF_FUZZ_REQUIRE(std::isfinite(v));
    } catch (const lsf::Error&) {
    }
    return 0;
}
