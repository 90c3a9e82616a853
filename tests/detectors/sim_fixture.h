// Shared fixtures of the detector tests: a tiny simulated KITTI-format root written by lib/sim into
// a temp folder (with its gt_sampling database), the tiny SECOND config (sim/second.yaml shrunk
// with --set overrides), and a hand-made frame of one car on a ground plane.
#pragma once
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "detectors/config/config.h"
#include "detectors/config/grid_info.h"
#include "detectors/datasets/processor/data_processor.h"
#include "lib/augment/gt_sampling.h"
#include "lib/core/rng.h"
#include "lib/io/kitti.h"
#include "lib/sim/simulator.h"

namespace lsf::det::test {

inline std::string cfg_path(const std::string& rel) { return std::string(LSF_SOURCE_DIR) + "/data/cfgs/" + rel; }

// n frames of `p` (seed `seed`) written by lib/sim into a fresh /tmp/lsf_<name>_<pid>, with ring
// files; ImageSets/train.txt lists every frame.
inline std::string write_sim_root(const std::string& name, const sim::SimProfile& p, uint64_t seed, int n) {
    namespace fs = std::filesystem;
    const fs::path root = fs::temp_directory_path() / ("lsf_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(root);
    for (const char* d : {"velodyne", "ring", "label_2", "calib", "image_2"}) fs::create_directories(root / "training" / d);
    std::vector<std::string> ids;
    for (int i = 0; i < n; ++i) {
        char id[16];  // "%06d" of any int fits
        std::snprintf(id, sizeof id, "%06d", i);
        sim::write_sim_frame(root.string(), id, sim::simulate_frame(p, seed, i));
        ids.push_back(id);
    }
    fs::create_directories(root / "ImageSets");
    write_image_set((root / "ImageSets/train.txt").string(), ids);
    return root.string();
}

// n frames (seed 17) of a 32-beam sensor, 3-4 cars and 1-2 pedestrians within 22 m in front;
// ImageSets/train.txt and val.txt both list every frame.
inline std::string make_sim_root(const std::string& tag, int n = 2) {
    namespace fs = std::filesystem;
    sim::SimProfile p;
    p.sensor.beams = 32;
    p.sensor.points_per_beam = 1024;
    p.scene.label_max_range = 22;
    p.scene.label_fov_deg = {-60, 60};
    p.scene.classes = {sim::default_class("Car"), sim::default_class("Pedestrian")};
    p.scene.classes[0].count = {3, 4};
    p.scene.classes[1].count = {1, 2};
    const fs::path root = write_sim_root("det_" + tag, p, 17, n);
    // The tests train and evaluate on the same frames: both splits list them all.
    fs::copy_file(root / "ImageSets/train.txt", root / "ImageSets/val.txt");
    // the gt_sampling database the sim/ configs train with (what `lsf gt-database ROOT` writes)
    augment::save_gt_database((root / "lsf_gt_database_train.bin").string(),
                              augment::build_gt_database(KittiDataset(root.string())));
    return root.string();
}

inline DetectorConfig tiny_sim_second() {
    DetectorConfig c = load_config(cfg_path("sim/second.yaml"));
    apply_overrides(c, {"DATA_CONFIG.POINT_CLOUD_RANGE=0,-12.8,-3,25.6,12.8,1",
                        "MODEL.BACKBONE_3D.NUM_FILTERS=4,8,16,16,32", "MODEL.MAP_TO_BEV.NUM_BEV_FEATURES=64",
                        "MODEL.BACKBONE_2D.LAYER_NUMS=1,1", "MODEL.BACKBONE_2D.NUM_FILTERS=16,32",
                        "MODEL.BACKBONE_2D.NUM_UPSAMPLE_FILTERS=32,32"});
    return c;
}

// A ground plane and one car-sized cluster with its box, through the config's data processor
// (for train or test).
inline FrameData one_car_frame(const DetectorConfig& c, bool training) {
    FrameData f;
    Rng pts(9);
    for (int i = 0; i < 2000; ++i)
        f.points.insert(f.points.end(), {float(pts.uniform(0.5, 25)), float(pts.uniform(-12, 12)), -1.7f, 0.3f});
    for (int i = 0; i < 600; ++i)
        f.points.insert(f.points.end(), {float(pts.uniform(8, 12)), float(pts.uniform(-0.8, 0.8)),
                                         float(pts.uniform(-1.7, -0.2)), 0.3f});
    f.gt.boxes = {10, 0, -0.95f, 3.9f, 1.6f, 1.56f, 0};
    f.gt.labels = {1};
    Rng data_rng(1);
    process_frame(c, voxel_config(c, grid_info(c)), training, data_rng, f);
    return f;
}

}  // namespace lsf::det::test
