// libFuzzer target: ImageSets/<split>.txt. Accepted ids are non-empty and unique.
#include <set>
#include <string>

#include "lib/io/kitti.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::string text(reinterpret_cast<const char*>(data), size);
    try {
        std::vector<std::string> ids = lsf::parse_image_set(text, "fuzz_split.txt");
        std::set<std::string> s(ids.begin(), ids.end());
        LSF_FUZZ_REQUIRE(s.size() == ids.size());
        for (const std::string& id : ids) LSF_FUZZ_REQUIRE(!id.empty());
    } catch (const lsf::Error&) {
    }
    return 0;
}
