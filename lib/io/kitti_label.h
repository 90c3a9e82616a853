// One KITTI label / result line (docs/io.md): 15 fields, plus a score in
// result files. Fields are doubles because the evaluation compares e.g. truncation 0.15 exactly.
// Readers and writers: lib/io/kitti.h.
#pragma once
#include <array>
#include <string>

#include "lib/geometry/box.h"

namespace lsf {

struct KittiObject {
    std::string type;               // Car, Van, Truck, Pedestrian, Person_sitting, Cyclist, Tram, Misc, DontCare
    double truncated = 0;           // 0..1
    int occluded = 0;               // 0..3
    double alpha = 0;               // observation angle, [-pi, pi]; -10 = unknown
    std::array<double, 4> bbox{};   // 2D box left, top, right, bottom (pixels)
    CameraBox box;                  // h w l, x y z (bottom centre), ry
    double score = 0;               // result files only
    bool has_score = false;
};

}  // namespace lsf
