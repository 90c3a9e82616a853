// Evaluation of a detector on a KITTI-format split (OpenPCDet tools/eval_utils/eval_utils.py
// eval_one_epoch + kitti_dataset.evaluation): predict every frame (eval mode, batch 1), convert to
// KITTI result objects, optionally write <result_dir>/NNNNNN.txt, then the KITTI evaluation of
// lib/eval against label_2 (all label types kept, so DontCare / Van are handled as the devkit does).
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "detectors/datasets/dataset.h"
#include "detectors/detector.h"
#include "lib/eval/kitti_eval.h"

namespace lsf::det {

struct EvalRunOptions {
    std::string result_dir;     // "" = do not write result files
    int64_t max_frames = -1;    // evaluate only the first N frames (-1 = all)
};

struct EvalRun {
    std::vector<std::string> ids;
    std::vector<std::vector<KittiObject>> gt, det;  // per frame, camera frame
    std::vector<Detections> raw;                    // per frame, LiDAR frame
    eval::EvalResult result;
    std::string table;                              // OpenPCDet's printed AP table
    double seconds_per_frame = 0;                   // predict() only (no I/O)
};

EvalRun evaluate_detector(Detector3D& det, const DetectorConfig& cfg, const DetectionDataset& data,
                          const EvalRunOptions& opts, const std::function<void(int64_t done, int64_t total)>& progress = {});

// Moderate 3-D AP_R40 of a class from an EvalResult (first overlap set = 0.7 for Car); -1 if absent.
double ap3d_r40_moderate(const eval::EvalResult& r, const std::string& cls);

}  // namespace lsf::det
