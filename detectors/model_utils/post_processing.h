// Post-processing of one frame's box predictions (pcdet/models/detectors/detector3d_template.py
// post_processing with model_utils/model_nms_utils.py; docs/detectors.md): sigmoid scores,
// class-agnostic (MULTI_CLASSES_NMS False: max over classes, score >= SCORE_THRESH, top
// NMS_PRE_MAXSIZE, rotated-BEV NMS at NMS_THRESH, keep NMS_POST_MAXSIZE) or per class.
#pragma once
#include <cstdint>
#include <vector>

#include "detectors/config/schema.h"
#include "lib/geometry/box.h"

namespace lsf::det {

struct Detections {  // one frame, highest score first (class-agnostic)
    std::vector<Box3D> boxes;
    std::vector<float> scores;
    std::vector<int> labels;  // 1-based index into CLASS_NAMES
};

struct FramePredictions {  // borrowed views of one frame
    const float* cls = nullptr;    // (N, num_class) logits (or probabilities if normalized)
    const float* boxes = nullptr;  // (N, 7)
    int64_t num_boxes = 0;
    int num_class = 1;
    bool normalized = false;       // cls already in [0, 1] (e.g. an IoU head's sigmoid)
    const int* labels = nullptr;   // (N) 1-based labels to use instead of the argmax (ROI labels)
};

Detections post_process(const FramePredictions& p, const PostProcessingConfig& cfg);

}  // namespace lsf::det
