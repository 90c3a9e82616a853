// Detections -> KITTI result objects (pcdet/datasets/kitti/kitti_dataset.py
// generate_prediction_dicts): LiDAR boxes to the camera frame, alpha = -atan2(-y, x) + ry, the 2-D
// box = the projected 3-D box clipped to the image, score kept; written one file per frame
// (NNNNNN.txt, empty when nothing was detected) by lib/io write_kitti_result.
#pragma once
#include <string>
#include <vector>

#include "detectors/model_utils/post_processing.h"
#include "lib/geometry/box.h"
#include "lib/io/kitti_label.h"

namespace lsf::det {

std::vector<KittiObject> to_kitti_objects(const Detections& d, const std::vector<std::string>& class_names,
                                          const Calib& calib, int image_w, int image_h);

}  // namespace lsf::det
