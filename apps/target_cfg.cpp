// target_cfg_overrides: see target_cfg.h.
#include "apps/target_cfg.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>

#include "detectors/config/config.h"
#include "lib/core/check.h"
#include "lib/io/io_util.h"

namespace lsf::app {
namespace {

const char* const kModelKeys[] = {"POINT_CLOUD_RANGE", "DATA_PROCESSOR", "DATA_AUGMENTOR", "POINT_FEATURE_ENCODING"};

struct Flattener {
    std::string path;
    std::vector<std::string> out;
    std::vector<int> lines;

    void walk(const YAML::Node& n, const std::string& key) {
        if (n.IsMap()) {
            for (const auto& kv : n) walk(kv.second, key + "." + kv.first.as<std::string>());
            return;
        }
        YAML::Emitter e;
        e << YAML::Flow << n;
        LSF_CHECK(e.good(), "--target-cfg %s:%d: %s: cannot write the value back", path.c_str(), n.Mark().line + 1,
                  key.c_str());
        out.push_back(key + "=" + e.c_str());
        lines.push_back(n.Mark().line + 1);
    }
};

}  // namespace

std::vector<std::string> target_cfg_overrides(const std::string& path, std::vector<std::string>* kept) {
    LSF_CHECK(file_exists(path), "--target-cfg: %s not found", path.c_str());
    YAML::Node root;
    try {
        root = YAML::LoadFile(path);
    } catch (const YAML::Exception& e) {
        LSF_FAIL("--target-cfg %s: %s", path.c_str(), e.what());
    }
    LSF_CHECK(root.IsMap(), "--target-cfg %s: expected a mapping of DATA_CONFIG keys", path.c_str());
    Flattener f{path, {}, {}};
    for (const auto& kv : root) {
        const std::string k = kv.first.as<std::string>();
        LSF_CHECK(k != "_BASE_CONFIG_", "--target-cfg %s:%d: _BASE_CONFIG_ is not supported here (list the target's "
                  "keys in the file)", path.c_str(), kv.first.Mark().line + 1);
        if (std::find(std::begin(kModelKeys), std::end(kModelKeys), k) != std::end(kModelKeys)) {
            if (kept) kept->push_back(k);
            continue;
        }
        f.walk(kv.second, "DATA_CONFIG." + k);
    }
    det::DetectorConfig probe;  // the schema's check of every key and value, with the file's line
    for (size_t i = 0; i < f.out.size(); ++i) {
        try {
            det::apply_overrides(probe, {f.out[i]});
        } catch (const Error& e) {
            LSF_FAIL("--target-cfg %s:%d: %s", path.c_str(), f.lines[i], e.what());
        }
    }
    try {
        det::validate_config(probe);  // cross-key checks (SHIFT_COOR's length, EVAL_MODE's value, ...)
    } catch (const Error& e) {
        LSF_FAIL("--target-cfg %s: %s", path.c_str(), e.what());
    }
    return f.out;
}

}  // namespace lsf::app
