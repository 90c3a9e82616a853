// GT sampling (OpenPCDet pcdet/datasets/augmentor/database_sampler.py; docs/detectors.md): a
// database of every labelled object's points cut out of the training frames
// (`lsf gt-database ROOT` writes ROOT/lsf_gt_database_<split>.bin), and the training-time paste
// of sampled objects into a frame. A candidate is skipped when it collides with an existing or
// already-sampled box (BEV IoU > 0) or with the scene's points (more than max_collision_points
// scene points inside the box above its bottom slab, e.g. a wall or a tree); the remaining scene
// points inside pasted boxes (the ground under them) are removed, then the object points added.
// With place_on_ground, a candidate is first moved vertically so its bottom sits on the scene's
// ground under it (the 20th percentile height of the scene points in its footprint + 0.3 m),
// the role OpenPCDet's road planes play; frames of different slopes then still line up.
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "lib/augment/aug_frame.h"
#include "lib/core/rng.h"
#include "lib/io/kitti_dataset.h"

namespace lsf::augment {

struct GtEntry {
    std::string name;           // class
    std::string frame_id;       // source frame
    Box3D box;                  // LiDAR frame of the source frame
    int difficulty = -1;        // KITTI 0 easy, 1 moderate, 2 hard, -1 none
    std::vector<float> points;  // (n, dim) relative to the box centre (x, y, z - centre), features as read
    std::vector<uint8_t> ring;  // (n,) or empty
    int64_t num_points(int dim) const { return int64_t(points.size()) / dim; }
};

struct GtDatabase {
    int dim = 4;
    std::vector<GtEntry> entries;
};

// KITTI difficulty of a label (2-D box height >= 40 / 25 / 25 px, occlusion <= 0 / 1 / 2,
// truncation <= 0.15 / 0.3 / 0.5), -1 when none applies.
int kitti_difficulty(const KittiObject& o);

// Every labelled object (not DontCare) of every frame of ds, with the points inside its box.
GtDatabase build_gt_database(const KittiDataset& ds);
// Binary file: magic "LSFGTDB1", then entries (see gt_sampling.cpp); atomic write.
void save_gt_database(const std::string& path, const GtDatabase& db);
GtDatabase load_gt_database(const std::string& path);  // errors name the file and byte offset

struct GtSamplingConfig {
    std::map<std::string, int> sample_groups{{"Car", 15}};  // target objects per class
    std::map<std::string, int> min_points{{"Car", 5}};      // database filter by points
    bool skip_no_difficulty = true;  // drop entries with difficulty -1 (OpenPCDet filter_by_difficulty)
    bool limit_whole_scene = true;   // sample target - existing
    int max_collision_points = 3;    // scene points allowed inside a candidate above its bottom slab
    double bottom_slab = 0.3;        // m; scene points this close to the box bottom are ground
    bool place_on_ground = true;     // move a sampled box to the local ground (OpenPCDet USE_ROAD_PLANE)
};

// Pastes sampled objects into f; returns how many were pasted. The ring field is kept only when
// every pasted entry has one (else it is cleared).
int gt_sample(const GtDatabase& db, const GtSamplingConfig& cfg, Rng& rng, AugFrame* f);

}  // namespace lsf::augment
