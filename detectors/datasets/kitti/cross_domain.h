// The cross-domain settings of a target dataset, as ST3D's KittiDataset applies them
// (pcdet/datasets/kitti/kitti_dataset.py: get_lidar / __getitem__ and generate_prediction_dicts):
// DATA_CONFIG.SHIFT_COOR moves the points and GT boxes of every loaded frame (training and test)
// and is subtracted from the predictions before they are written and evaluated;
// DATA_CONFIG.TEST.BOX_FILTER.FOV_FILTER then keeps the predictions whose centre projects into the
// image with a 5-px margin (get_fov_flag with margin=5). DATA_CONFIG.TEST.EVAL_IN_RANGE (this
// project's) limits the evaluation to the model's range. Protocol: docs/eval.md.
#pragma once
#include <vector>

#include "detectors/config/schema.h"
#include "detectors/model_utils/post_processing.h"
#include "lib/geometry/box.h"
#include "lib/io/kitti_label.h"
#include "lib/io/point_cloud.h"

namespace lsf::det {

// ST3D's FOV filter margin in pixels.
constexpr double kFovFilterMarginPx = 5.0;

// x, y, z of every point (the first three columns) and every box centre += shift ([] = nothing).
void shift_points_and_boxes(const std::vector<double>& shift, PointCloud* points, std::vector<Box3D>* boxes);
// Predicted box centres -= shift: back to the dataset's own LiDAR frame.
void unshift_detections(const std::vector<double>& shift, Detections* d);
// Keeps the detections whose LiDAR centre c has depth >= 0 and projects (P2) to
// -margin <= u < W + margin, -margin <= v < H + margin (order kept).
void fov_filter_detections(Detections* d, const Calib& calib, int image_w, int image_h,
                           double margin = kFovFilterMarginPx);
// The predictions of a frame in the network's frame -> the dataset's frame, as ST3D: unshift,
// then the FOV filter when DATA_CONFIG.TEST.BOX_FILTER.FOV_FILTER (image size needed then).
void to_dataset_frame(const DataConfig& d, const Calib& calib, int image_w, int image_h, Detections* det);
// DATA_CONFIG.TEST.EVAL_IN_RANGE: the label or result objects (camera frame) whose centre, moved by
// SHIFT_COOR into the model's LiDAR frame, lies inside POINT_CLOUD_RANGE in x and y
// (x_min <= x < x_max, y_min <= y < y_max); DontCare regions are kept; order kept.
std::vector<KittiObject> objects_in_range(std::vector<KittiObject> objs, const Calib& calib, const DataConfig& d);

}  // namespace lsf::det
