// libFuzzer target: KITTI label_2 and result files. The first byte picks label or result mode;
// every accepted object must survive format -> parse unchanged (exact round trip).
#include <string>

#include "lib/io/kitti.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size == 0) return 0;
    bool result = data[0] & 1;
    std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
    std::vector<lsf::KittiObject> objs;
    try {
        objs = lsf::parse_kitti_objects(text, result, "fuzz.txt");
    } catch (const lsf::Error&) {
        return 0;
    }
    for (const lsf::KittiObject& o : objs) {
        std::string line = lsf::format_kitti_object(o, o.has_score);
        lsf::KittiObject b = lsf::parse_kitti_object(line, o.has_score, "roundtrip");
        LSF_FUZZ_REQUIRE(lsf::format_kitti_object(b, b.has_score) == line);
        LSF_FUZZ_REQUIRE(b.box.h == o.box.h && b.box.ry == o.box.ry && b.score == o.score && b.bbox == o.bbox);
    }
    return 0;
}
