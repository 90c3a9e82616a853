// Greedy non-maximum suppression of 3D boxes in bird's-eye view, as OpenPCDet
// pcdet/models/model_utils/model_nms_utils.py (class_agnostic_nms, multi_classes_nms) with
// iou3d_nms_utils.nms_gpu (rotated BEV IoU) or nms_normal_gpu (yaw ignored). A box is suppressed
// when its IoU with a kept, higher-scored box is > iou_thresh (strict). Order: score descending,
// ties by lower index (stable; OpenPCDet's torch sort leaves ties unspecified).
#pragma once
#include <vector>

#include "lib/geometry/box.h"

namespace lsf {

struct NmsConfig {
    double iou_thresh = 0.01;    // NMS_THRESH
    int pre_max = -1;            // NMS_PRE_MAXSIZE: top-k by score before NMS (-1 = all)
    int post_max = -1;           // NMS_POST_MAXSIZE: keep at most this many after (-1 = all)
    double score_thresh = -1e300;  // SCORE_THRESH: keep scores >= this before anything else
    bool rotated = true;         // true: rotated BEV IoU (nms_gpu); false: axis-aligned (nms_normal_gpu)
};

// Indices into boxes of the kept boxes, highest score first.
std::vector<int> nms_bev(const std::vector<Box3D>& boxes, const std::vector<double>& scores,
                         const NmsConfig& cfg);

// NMS separately within each label (labels[i] >= 0), each with its own pre/post top-k, as
// multi_classes_nms; the merged result is sorted by score descending (ties: lower index).
std::vector<int> nms_class_wise(const std::vector<Box3D>& boxes, const std::vector<double>& scores,
                                const std::vector<int>& labels, const NmsConfig& cfg);

// Axis-aligned BEV IoU ignoring yaw (nms_normal_gpu's overlap).
double iou_bev_axis_aligned(const Box3D& a, const Box3D& b);

}  // namespace lsf
