// ST3D pseudo-labels (Yang et al., CVPR 2021; CVMI-Lab/ST3D pcdet/utils/self_training_utils.py
// save_pseudo_label_batch, memory_ensemble_utils.py consistency_ensemble / memory_ensemble,
// data_augmentor.py adjust_augment_intensity): the score rules that turn one frame's detections
// into positive and ignore labels, the memory ensemble that merges them with the previous round's,
// the per-frame store written to the run folder, and the curriculum augmentation ranges.
// A label -k marks an ignored box of class k, as the target assigners read GtBoxes.
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "detectors/config/schema.h"
#include "detectors/model_utils/post_processing.h"
#include "lib/geometry/box.h"

namespace lsf::det {

struct PseudoBox {
    Box3D box;         // LiDAR frame of the model input (after DATA_CONFIG_TAR.SHIFT_COOR)
    int label = 0;     // k >= 1 positive class k, -k ignored
    float score = 0;   // the detection score (SECOND-IoU: the IoU-rectified score of post-processing)
    int counter = 0;   // memory voting: rounds in a row the box was not matched
};
using FramePseudoLabels = std::vector<PseudoBox>;

// save_pseudo_label_batch: boxes with score < neg_thresh[k - 1] dropped (neg_thresh empty: none),
// then score < score_thresh[k - 1] -> label -k (ignored), else k. Counters 0, detection order kept.
FramePseudoLabels pseudo_labels_from_detections(const Detections& d, const std::vector<double>& score_thresh,
                                                const std::vector<double>& neg_thresh);

// consistency_ensemble of one class: `old` (the previous round) against `cur` (this round).
//  - cur empty: every old counter + 1, old returned (no voting, as ST3D);  old empty: cur returned.
//  - each old box takes its highest-3-D-IoU new box (the first on ties); IoU >= iou_thresh matches:
//    the new box replaces it when its score is higher, and its counter is reset to 0;
//  - with MEMORY_VOTING, unmatched old boxes count + 1, counter >= IGNORE_THRESH -> ignored (-|k|),
//    counter >= RM_THRESH -> removed;
//  - new boxes whose best IoU with every old box is < iou_thresh are appended (their counter 0).
FramePseudoLabels consistency_ensemble(const FramePseudoLabels& old, const FramePseudoLabels& cur,
                                       const MemoryEnsembleConfig& cfg);
// memory_ensemble: consistency_ensemble per class |label| (classes in increasing order, results
// concatenated) when the two rounds hold more than one class between them; old when both are empty.
FramePseudoLabels memory_ensemble(const FramePseudoLabels& old, const FramePseudoLabels& cur,
                                  const MemoryEnsembleConfig& cfg);

// One round of pseudo-labels: frame id -> boxes, made at the start of `epoch`.
struct PseudoLabelSet {
    int epoch = -1;
    std::map<std::string, FramePseudoLabels> frames;
};
// Text, one box a line, every value printed so that it reads back bit for bit; written to PATH.tmp.PID and renamed.
std::string pseudo_labels_to_text(const PseudoLabelSet& s);
void write_pseudo_labels(const std::string& path, const PseudoLabelSet& s);
// Errors name the file and line.
PseudoLabelSet read_pseudo_labels(const std::string& path);
// FNV-1a 64 of a file's bytes (checkpoints record the pseudo-labels they were trained with).
uint64_t file_fingerprint(const std::string& path);

// Positive and ignored boxes per frame, summed over a set (logs, metrics.csv).
struct PseudoLabelCounts {
    int64_t positive = 0, ignored = 0, frames = 0;
};
PseudoLabelCounts count_pseudo_labels(const PseudoLabelSet& s);

// The epoch rules of ST3D's train_model_st: pseudo-labels are made at the start of epoch e when
// e is in UPDATE_PSEUDO_LABEL or (e > 0 and e % UPDATE_PSEUDO_LABEL_INTERVAL == 0).
bool is_pseudo_label_epoch(const SelfTrainConfig& s, int epoch);
// PROG_AUG: how many UPDATE_AUG epochs are <= epoch (0 when disabled).
int prog_aug_level(const SelfTrainConfig& s, int epoch);
// The target augmentation ranges widened `level` times by `scale` around their centre (1 for the
// scalings, 0 for the rotations): random_object_scaling SCALE_UNIFORM_NOISE, random_object_rotation
// ROT_UNIFORM_NOISE, random_world_rotation WORLD_ROT_ANGLE, random_world_scaling WORLD_SCALE_RANGE.
// A range that is not symmetric about its centre is an error (as ST3D's assertion), naming it.
DataAugmentorConfig prog_aug_config(const DataAugmentorConfig& base, double scale, int level);

}  // namespace lsf::det
