// YAML <-> SimProfile for `lsf simulate` (schema: docs/simulator.md). Lives in apps/
// because lib/ never depends on yaml-cpp. Unknown keys, wrong types and out-of-range values are
// errors naming the file and line; omitted fields keep the defaults of lib/sim/sensor_profile.h.
#pragma once
#include <cstdint>
#include <string>

#include "lib/sim/sensor_profile.h"

namespace lsf::app {

// Reads a profile file. A top-level `generated:` block (written by lsf simulate into
// ROOT/profile.yaml) is accepted and ignored, so a dataset's profile can be fed back in.
sim::SimProfile load_sim_profile(const std::string& path);
sim::SimProfile parse_sim_profile(const std::string& text, const std::string& name);

// The profile as YAML text that load_sim_profile reads back to the same values, followed by a
// `generated:` block with the seed and frame counts.
std::string sim_profile_to_yaml(const sim::SimProfile& p, uint64_t seed, int64_t frames, int64_t val_frames);

}  // namespace lsf::app
