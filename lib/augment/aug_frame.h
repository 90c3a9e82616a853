// The sample the training-time augmentations work on (docs/detectors.md, docs/method.md):
// a point cloud with its LiDAR-frame GT boxes and their class names. Every augmentation keeps
// points and boxes consistent (a point inside a box before is inside the moved box after) and
// keeps the ring field aligned with the points when it is present.
#pragma once
#include <string>
#include <vector>

#include "lib/geometry/box.h"
#include "lib/io/point_cloud.h"

namespace lsf::augment {

struct AugFrame {
    PointCloud points;               // (N, dim) x y z + features; ring optional, (N,)
    std::vector<Box3D> boxes;        // (M,) LiDAR frame
    std::vector<std::string> names;  // (M,) class of each box
};

// Keeps the points whose keep[i] != 0 (and their ring values), in order.
void filter_points(PointCloud* pc, const std::vector<uint8_t>& keep);
// Clears keep[i] for the background points (owner[i] < 0, points_in_boxes' "no box") inside `box`:
// what an object augmentation does where a moved or grown box now covers the scene.
void drop_background_in_box(const PointCloud& pc, const std::vector<int32_t>& owner, const Box3D& box,
                            std::vector<uint8_t>* keep);
// Keeps the boxes (and names) whose keep[j] != 0, in order.
void filter_boxes(AugFrame* f, const std::vector<uint8_t>& keep);

}  // namespace lsf::augment
