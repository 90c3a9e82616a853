// The multi-sensor LiDAR simulator (docs/simulator.md): one frame = a generated scene seen by a
// spinning LiDAR, with KITTI labels (truncation, occlusion from visible rays, 2-D boxes) and a
// KITTI calib. Deterministic: a frame depends only on (profile, seed, frame index), never on
// the thread count (each ray draws from its own counter-based stream; rays are cast in
// parallel over beams and concatenated in beam order).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "lib/geometry/box.h"
#include "lib/io/kitti_label.h"
#include "lib/io/point_cloud.h"
#include "lib/sim/scene.h"
#include "lib/sim/sensor_profile.h"

namespace lsf::sim {

constexpr int kImageWidth = 1242, kImageHeight = 375;  // the KITTI camera the calib describes

struct SimFrame {
    PointCloud points;                  // (N, 4) x y z intensity, beam-major firing order; ring set
    std::vector<int32_t> point_object;  // (N,) Scene::objects index hit, -1 = ground or clutter
    Scene scene;
    std::vector<KittiObject> labels;          // labelled objects, KITTI camera frame
    std::vector<int32_t> label_object;        // Scene::objects index of each label
    std::vector<int> rays_hit, rays_crossed;  // per object: first-hit rays, rays crossing it
    Calib calib;
};

// The calibration every simulated frame carries: KITTI's P2 (1242 x 375 camera), R0_rect = I,
// Tr_velo_to_cam = the exact axis change (x_cam = -y, y_cam = -z, z_cam = x) with KITTI's offset.
Calib simulator_calib();

// Seed of one frame's streams.
uint64_t frame_seed(uint64_t seed, int64_t frame_index);

SimFrame simulate_frame(const SimProfile& profile, uint64_t seed, int64_t frame_index);

// KITTI occlusion level from the fraction of an object's rays that see it first:
// >= 0.8 -> 0, >= 0.4 -> 1, otherwise 2; 3 (unknown) when no ray crosses the object.
int occlusion_level(int rays_hit, int rays_crossed);

// Writes training/{velodyne,ring,label_2,calib,image_2}/<id>.* under root (creating the folders);
// image_2 is a blank 1242 x 375 PNG (no camera is simulated; KITTI tools and the camera-FOV
// crop read the image size from it).
void write_sim_frame(const std::string& root, const std::string& id, const SimFrame& frame);

}  // namespace lsf::sim
