// Shared helpers of the command-line tests (tests/apps, tests/sim: the folders whose tests depend on
// the `lsf` target, LSF_BIN): run `lsf ARGS` in a shell and collect its exit code and output; the
// small simulated dataset and the tiny SECOND-IoU training the apps tests start from.
#pragma once
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace lsf::test {

struct CmdResult {
    int code = -1;    // exit status; -1 when the shell could not start or the process was killed
    std::string out;  // stdout + stderr
};

// Run a shell command line, stdout + stderr collected. Passive OpenMP waiting unless the environment
// sets a policy: on a machine shared with other jobs, spinning worker threads make each small
// parallel region wait for descheduled spinners (30x slower measured under load).
inline CmdResult run_shell(const std::string& command_line) {
    CmdResult r;
    const char* wp = std::getenv("OMP_WAIT_POLICY");
    const std::string cmd = std::string(wp ? "" : "OMP_WAIT_POLICY=passive ") + command_line + " 2>&1";
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) return r;
    char buf[4096];
    size_t n;
    while ((n = fread(buf, 1, sizeof(buf), p)) > 0) r.out.append(buf, n);
    const int st = pclose(p);
    r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    return r;
}

// An empty folder /tmp/lsf_test_NAME_PID (emptied first when an earlier run left it).
inline std::string fresh_tmp_dir(const std::string& name) {
    namespace fs = std::filesystem;
    const std::string d =
        (fs::temp_directory_path() / ("lsf_test_" + name + "_" + std::to_string(::getpid()))).string();
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

// `lsf ARGS` through the built binary.
inline CmdResult run_lsf(const std::string& args) {
    return run_shell(std::string(LSF_BIN) + " " + args);
}

// A 32-beam sensor in front of the car, 4..7 cars inside the tiny config's 25.6 x 25.6 m window.
inline const char* const kSmallProfile = R"(sensor:
  name: kitti-small
  beams: 32
  elevation_deg: {min: -23.6, max: 3.2}
  points_per_beam: 700
  azimuth_fov_deg: [-50, 50]
  mount_height: 1.73
  min_range: 2.5
  max_range: 60.0
scene:
  label_fov_deg: [-45, 45]
  label_max_range: 24.0
  classes:
    Car: {count: [4, 7], length: [3.89, 0.40], width: [1.62, 0.12], height: [1.53, 0.12]}
    Pedestrian: {count: [0, 0]}
    Cyclist: {count: [0, 0]}
)";

// kSmallProfile with range noise, dropout, intensity noise, clutter, parked cars and a sloped
// ground: the frames of the training tests.
inline const char* const kSmallNoisyProfile = R"(sensor:
  name: kitti-small
  beams: 32
  elevation_deg: {min: -23.6, max: 3.2}
  points_per_beam: 700
  azimuth_fov_deg: [-50, 50]
  mount_height: 1.73
  min_range: 2.5
  max_range: 60.0
  range_noise_std: 0.02
  dropout: 0.03
  intensity_noise_std: 0.03
scene:
  label_fov_deg: [-45, 45]
  label_max_range: 24.0
  classes:
    Car: {count: [4, 7], length: [3.89, 0.40], width: [1.62, 0.12], height: [1.53, 0.12]}
    Pedestrian: {count: [0, 0]}
    Cyclist: {count: [0, 0]}
  clutter: {buildings: [1, 3], walls: [0, 1], poles: [2, 6], trees: [2, 6]}
  parked_fraction: 0.5
  ground: {slope_deg_max: 1.0, roughness: 0.02}
)";

// Writes `profile` to DIR/profile.yaml and runs `lsf simulate` on it: `frames` training and
// `val_frames` validation frames of seed 7 into DIR/sim.
inline CmdResult simulate_profile(const std::string& dir, const std::string& profile, int frames, int val_frames) {
    std::ofstream(dir + "/profile.yaml") << profile;
    return run_lsf("simulate --profile " + dir + "/profile.yaml --frames " + std::to_string(frames) +
                   " --val-frames " + std::to_string(val_frames) + " --seed 7 --out " + dir + "/sim");
}

inline const std::string kTinyCfg = std::string(LSF_SOURCE_DIR) + "/data/cfgs/sim/second_iou_tiny.yaml";
// No augmentation (memorise the frames as they are), whatever the config's list holds.
inline const std::string kNoAug =
    " --set DATA_CONFIG.DATA_AUGMENTOR.DISABLE_AUG_LIST=gt_sampling,random_world_flip,random_world_rotation,"
    "random_world_scaling";

// `lsf train` of kTinyCfg on DATA into OUT, without augmentation or progress bar.
inline std::string tiny_train_args(const std::string& data, const std::string& out) {
    return "train --cfg " + kTinyCfg + " --data " + data + " --out " + out + kNoAug + " --no-progress";
}

}  // namespace lsf::test
