// Confidence-based selection (LSF paper Sec. IV-A, CBS; docs/method.md; 3DOD-LSF
// train_general_utils.py confident_selection): each iteration the student (eval mode, no grad,
// full test post-processing) detects on every candidate density; the frame score is the mean
// score of the predictions whose best 3-D IoU with a GT box is > IoU_th (strict), 0 when there is
// no GT, no prediction or no match; c_k = mean over the batch; w_k = max(counts[k], 1) /
// sum_j max(counts[j], 1); k* = argmin c_k w_k (first index on ties); counts[k*] += 1.
// `random` picks uniformly (the paper's "BDS only" ablation).
#pragma once
#include <cstdint>
#include <vector>

#include "detectors/dense_heads/target_assigner/axis_aligned_target_assigner.h"
#include "detectors/model_utils/post_processing.h"
#include "lib/core/rng.h"

namespace lsf::det {

// One frame: the mean score of the predictions matching a GT box at 3-D IoU > iou_thresh
// (lib/geometry iou_3d). Trailing all-zero GT rows (batch padding) are dropped first.
double frame_confidence(const Detections& pred, const GtBoxes& gt, double iou_thresh = 0.7);

// c_k of one candidate batch: the mean of frame_confidence over its frames (preds[i] with gt[i]).
double candidate_confidence(const std::vector<Detections>& preds, const std::vector<GtBoxes>& gt,
                            double iou_thresh = 0.7);

struct Selection {
    int selected = 0;                 // k*
    bool tie = false;                 // the minimum S_k was attained by more than one candidate
    std::vector<double> confidence;   // c_k (empty for random selection)
    std::vector<double> weighted;     // S_k = c_k w_k (empty for random selection)
};

// Confidence selection from c_k; counts (K) is the running selection histogram, updated in place.
Selection select_by_confidence(const std::vector<double>& confidence, std::vector<int64_t>* counts);
// Uniform choice from rng (one rng.below(K) draw); counts[k*] += 1 as well (the histogram).
Selection select_random(int num_candidates, Rng& rng, std::vector<int64_t>* counts);

}  // namespace lsf::det
