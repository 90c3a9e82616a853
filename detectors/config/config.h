// Loading OpenPCDet-style YAML configs into the typed schema (detectors/config/schema.h), as
// pcdet/config.py (cfg_from_yaml_file, merge_new_config, cfg_from_list) and tools/train.py (TAG,
// EXP_GROUP_PATH, output/<EXP_GROUP_PATH>/<TAG>/<extra_tag>/) do. `_BASE_CONFIG_: cfgs/...` resolves
// against the data/ folder (OpenPCDet: tools/), so OpenPCDet files load unchanged. Unknown keys,
// wrong types, a key given twice in one mapping and bad overrides throw lsf::Error naming the
// file, line and key path (errors a --set override causes name the override).
#pragma once
#include <string>
#include <vector>

#include "detectors/config/schema.h"
#include "lib/core/check.h"

namespace lsf::det {

struct ConfigLoadOptions {
    // Folder that `_BASE_CONFIG_: cfgs/...` paths are relative to. Empty: the parent of the last
    // "cfgs" folder in the config's path, else the config's own folder.
    std::string data_dir;
};

DetectorConfig load_config(const std::string& path, const ConfigLoadOptions& opts = {});
// The same from text (tests, checkpoints that carry their config); `name` is used in errors.
DetectorConfig load_config_string(const std::string& yaml, const std::string& name,
                                  const ConfigLoadOptions& opts = {});

// One override: the key path must exist in the schema (list elements by index: "A.B.0.c"), the
// value must parse as the field's type; lists as "a,b,c" or "[a, b, c]", mappings as "k:v,k2:v2".
void apply_override(DetectorConfig& cfg, const std::string& key, const std::string& value);
// OpenPCDet's `--set K1 V1 K2 V2 ...` pair grammar, also accepting "K=V" tokens.
void apply_overrides(DetectorConfig& cfg, const std::vector<std::string>& tokens);

// Where a key's value came from, for error messages: "config override --set KEY=VALUE" when an
// applied override set that key (or a part of it, or the section holding it), else "config FILE",
// with " (after --set K=V, ...)" when other overrides were applied.
std::string config_origin(const DetectorConfig& cfg, const std::string& key);

// Consistency checks a model builder relies on (known NAMEs, list lengths, one anchor config per
// class, thresholds ordered); throws naming the config file and key.
void validate_config(const DetectorConfig& cfg);

// The effective config as YAML (OpenPCDet key names; loads back to the same config).
std::string config_to_yaml(const DetectorConfig& cfg);

// TAG = the file stem; EXP_GROUP_PATH = the folders between "cfgs/" and the file ("" if none).
std::string config_tag(const std::string& path);
std::string config_exp_group_path(const std::string& path);
// <root>/<EXP_GROUP_PATH>/<TAG>/<extra_tag>
std::string config_output_dir(const DetectorConfig& cfg, const std::string& root = "output",
                              const std::string& extra_tag = "default");

// Convenience for the voxeliser and anchors: the transform_points_to_voxels entry (throws if absent).
const DataProcessorConfig& voxel_processor(const DetectorConfig& cfg);

}  // namespace lsf::det
