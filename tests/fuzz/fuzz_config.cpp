// libFuzzer target: detector config YAML text -> DetectorConfig (detectors/config, yaml-cpp) +
// validate_config. Bad text may only throw lsf::Error; a config that validates must print and read
// back to the same text (config_to_yaml round trip). `_BASE_CONFIG_` inputs are skipped: they name
// files to read, and this target exercises the text alone.
#include <string>

#include "detectors/config/config.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    if (text.find("_BASE_CONFIG_") != std::string::npos) return 0;
    lsf::det::ConfigLoadOptions opts;
    opts.data_dir = "/nonexistent-lsf-fuzz-dir";
    try {
        lsf::det::DetectorConfig c = lsf::det::load_config_string(text, "fuzz.yaml", opts);
        lsf::det::validate_config(c);
        const std::string yaml = lsf::det::config_to_yaml(c);
        const lsf::det::DetectorConfig back = lsf::det::load_config_string(yaml, "fuzz.yaml", opts);
        LSF_FUZZ_REQUIRE(lsf::det::config_to_yaml(back) == yaml);
    } catch (const lsf::Error&) {
    }
    return 0;
}
