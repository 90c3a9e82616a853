// apps/trainer.h. The application side of
// training and testing, shared by `lsf train`, `lsf test`, `lsf detect`, `lsf bench detector` and
// the later LSF teacher-student command (OpenPCDet tools/train.py, tools/test.py,
// tools/eval_utils/eval_utils.py). The optimisation loop itself (epochs, adam_onecycle, clipping,
// checkpoints, exact resume, NaN stop) is detectors/train_utils/train_utils.h (train_model); this
// file adds what a user sees around it: progress bar, log file, per-epoch validation AP, result
// files, evaluation, timings, and loading a model back from a checkpoint with its own config.
#pragma once
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "detectors/detector.h"
#include "detectors/train_utils/train_utils.h"
#include "lib/eval/kitti_eval.h"
#include "lib/io/kitti_label.h"
#include "nn/precision.h"

namespace lsf::app {

// A log file that also echoes to stdout (OpenPCDet's train_<date>.log).
class RunLog {
public:
    explicit RunLog(const std::string& path, bool echo = true);  // appends
    ~RunLog();
    void line(const std::string& s);  // one line, flushed
    void quiet_line(const std::string& s);  // to the file only

private:
    FILE* f_ = nullptr;
    bool echo_;
};

// --precision f32|bf16|int8 of `lsf detect`, `lsf test` and `lsf bench detector` (default f32),
// checked against the CPU here (nn::require_precision: lsf::Error naming the missing feature, exit 2)
// before any work.
class Args;
nn::Precision precision_option(const Args& a);

// --precision int8 (docs/performance.md, "int8 inference"): the calibration before the int8
// forwards, over --calib-frames N (default 8) frames of `split` of the KITTI-format root, taken
// evenly spaced (frame i N' / N for i < N, N' the split's size: deterministic), each loaded as
// `lsf test` loads it, predicted in f32 with the activation ranges recorded; then the model is
// switched to int8. Prints one line saying so (frames, ranges, time).
int calib_frames_option(const Args& a);
void calibrate_int8(det::Detector3D& model, const det::DetectorConfig& cfg, const std::string& root,
                    const std::string& split, int frames, FILE* log = stdout);
// The calibration as a small text file (written to a temp file + rename): "lsf-int8-calibration 1",
// then "frames N", "input_min V" and "act_max V ..." lines (%.9g: the floats round-trip exactly).
// read_int8_calibration errors name the file and line; use_int8_calibration sets it on the model
// (checked against it, errors naming the file) and switches the model to int8.
void write_int8_calibration(const std::string& path, const nn::Int8Calibration& c);
nn::Int8Calibration read_int8_calibration(const std::string& path);
void use_int8_calibration(det::Detector3D& model, const std::string& path, FILE* log = stdout);
// --calib-file FILE: use_int8_calibration; else calibrate_int8 on (root, split), then --save-calib FILE.
void int8_from_options(const Args& a, det::Detector3D& model, const det::DetectorConfig& cfg, const std::string& root,
                       const std::string& split, FILE* log = stdout);
// The same on frames already loaded (`lsf detect` on its own cloud, `lsf bench detector`).
void calibrate_int8(det::Detector3D& model, const std::vector<const det::Batch*>& batches, const std::string& what,
                    FILE* log = stdout);

// A nominal calibration for frames without one (`lsf detect` on a bare point file): KITTI's axis
// change (x_cam = -y, y_cam = -z, z_cam = x), R0 = I and a 721.5 px KITTI P2 at (609.6, 172.9).
Calib nominal_calib();

// Wall time per stage of inference, summed over frames (seconds).
struct StageTimes {
    double load = 0;      // read + crop + voxelise (DetectionDataset::get_item)
    double forward = 0;   // Detector3D::predict: network forward + post-processing (all of `stages`)
    double write = 0;     // result files
    int64_t frames = 0;
    std::vector<std::pair<std::string, double>> stages;  // per network stage, in order (det::StageTimer)
};

// Inference over a split, one frame at a time: one KITTI result file per frame in result_dir
// (atomic; "" = none); detections and result objects per frame in split order, in the dataset's
// frame (DATA_CONFIG.SHIFT_COOR subtracted, TEST.BOX_FILTER.FOV_FILTER applied). on_frame
// (optional) sees each processed frame and the network's detections in its frame (pictures).
struct InferenceOutput {
    std::vector<std::string> ids;
    std::vector<det::Detections> detections;      // LiDAR frame
    std::vector<std::vector<KittiObject>> objects;  // the result-file lines
    std::vector<Calib> calibs;                      // each frame's calibration, as read for its results
    std::vector<std::string> label_paths;           // each frame's label file (KittiDataset::label_path)
    StageTimes times;
};
using FrameCallback = std::function<void(int64_t index, const std::string& id, const det::FrameData& frame,
                                         const det::Detections& d)>;
InferenceOutput run_inference(det::Detector3D& det, const det::DetectorConfig& cfg, const std::string& root,
                              const std::string& split, const std::string& result_dir, bool progress,
                              const FrameCallback& on_frame = {});

// KITTI evaluation of inference output against the frames' label files (all label objects, as the
// devkit reads them) for the classes given, under the dataset config's evaluation keys: with
// TEST.EVAL_IN_RANGE only the objects inside POINT_CLOUD_RANGE (x, y) count; EVAL_MODE "overall" turns
// labels and results into ST3D's dummy-box objects (eval::to_overall_objects).
eval::EvalResult evaluate_frames(const InferenceOutput& inf, const std::vector<std::string>& classes,
                                 const det::DataConfig& dc);
// AP (percent) of class `cls`, metric (eval::k3d, kBev, kBbox), difficulty 0..2, first overlap set.
double ap_of(const eval::EvalResult& r, const std::string& cls, int metric, int difficulty, bool r40 = true);

// A BEV picture of a processed frame (points as fed to the network, its ground truth in green)
// and detections with score >= min_score (red), over the config's POINT_CLOUD_RANGE.
void render_frame_png(const std::string& path, const det::DetectorConfig& cfg, const det::FrameData& frame,
                      const det::Detections& d, double min_score);

// `lsf train` without the argument parsing: train_model with a progress bar, a log file
// (RUN_DIR/train.log), the per-iteration metrics CSV (RUN_DIR/metrics.csv, by train_model) and,
// every eval_every epochs, validation AP in RUN_DIR/eval_metrics.csv (+ results under
// RUN_DIR/eval/epoch_N/).
struct TrainAppOptions {
    det::TrainOptions train;
    int eval_every = 0;          // 0 = no validation during training
    std::string eval_split;      // "" = DATA_SPLIT.test
    bool progress = true;
};
det::TrainResult run_training(const det::DetectorConfig& cfg, const TrainAppOptions& o, RunLog& log);

}  // namespace lsf::app
