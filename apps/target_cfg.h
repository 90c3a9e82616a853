// `lsf test --target-cfg FILE`: a target domain's dataset settings as one YAML file (the keys of
// DATA_CONFIG, as an OpenPCDet dataset_configs file, e.g. data/cfgs/dataset_targets/) turned into
// `--set DATA_CONFIG.KEY=VALUE` overrides of the checkpoint's config. The keys that belong to the
// model (POINT_CLOUD_RANGE, DATA_PROCESSOR, DATA_AUGMENTOR, POINT_FEATURE_ENCODING) are kept from
// the checkpoint and listed in `kept`. Protocol: docs/eval.md, cross-domain evaluation.
#pragma once
#include <string>
#include <vector>

namespace lsf::app {

// Overrides in file order ("DATA_CONFIG.SHIFT_COOR=[0, 0, 1.6]", ...); each is checked against the
// schema here, so a bad key or value is an error naming FILE and its line.
std::vector<std::string> target_cfg_overrides(const std::string& path, std::vector<std::string>* kept);

}  // namespace lsf::app
