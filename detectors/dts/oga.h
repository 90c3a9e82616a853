// DTS's object graph alignment (OGA; Hu et al., "Density-Insensitive Unsupervised Domain
// Adaptation on 3D Object Detection", CVPR 2023; WoodwindHu/DTS Detector3DTemplate.get_graph_loss):
// the student's proposals are matched to the teacher's by 3-D IoU, and the matched objects of each
// network form a graph whose nodes carry the objects' ROI-head features and whose edges come from
// the boxes, A_ij = exp(-sum_k w_k (b_ik - b_jk)^2 / tau^2), w = [1, 1, 1, 5, 5, 5, 20], tau = 13.
// Per frame, with f the L2-normalised features (times the proposal score when reweighting):
//   L_inter = ||A_S - A_T||_F                        (no gradient: boxes are constants upstream)
//   L_GLR   = |sum_ij A_S,ij <f_S,i, f_S,j> - sum_ij A_T,ij <f_T,i, f_T,j>| / N^2
//   L_obj   = mean_i exp(-<f_S,i, f_T,i>)
// each summed over the frames and divided by the batch size; the loss is
//   w_inter ((1 - g) L_inter + g L_GLR) + w_obj L_obj   (CONSISTENCY_LOSS; g = GLR_loss_weight)
// and 0 when L_inter is 0 (upstream's rule: no frame matched, or identical graphs). The teacher side
// is a constant; the student's gradient reaches its features only. Composite of lib/ops.
#pragma once
#include <cstdint>
#include <utility>
#include <vector>

#include "lib/core/tensor.h"

namespace lsf::det {

struct OgaOptions {
    double inter_graph_weight = 0.3;  // CONSISTENCY_LOSS.inter_graph_loss_weight
    double glr_weight = 0.4;          // CONSISTENCY_LOSS.GLR_loss_weight
    double object_weight = 0.05;      // CONSISTENCY_LOSS.object_loss_weight
    double match_iou = 0.1;           // INTER_GRAPH_THRESHOLD (>=)
    double temperature = 13.0;        // TEMPERATURE
    bool reweight = true;             // GRAPH_MATRIX_REWEIGHT: features times the proposal scores
};

struct OgaObjects {  // one frame of one network's proposals
    Tensor features;            // (N, C) ROI-head embeddings (the student's with gradient)
    std::vector<float> boxes;   // (N, 7) x y z dx dy dz heading, in the frame both networks share
    std::vector<float> scores;  // (N) the proposals' scores (raw logits, OpenPCDet's roi_scores)
};

struct OgaTerms {
    Tensor loss;                   // () the weighted sum (differentiable into the student's features)
    double inter_graph = 0, glr = 0, object = 0;  // the unweighted terms, / batch
    int64_t matched = 0;           // matched pairs over the batch
};

// For each student box i: the teacher box of highest 3-D IoU (the first on ties); the pairs
// (i, j) with IoU >= thresh, in student order (a teacher box may match several).
std::vector<std::pair<int64_t, int64_t>> oga_match(const std::vector<float>& student_boxes,
                                                   const std::vector<float>& teacher_boxes, double thresh);

// (N, N) edge weights exp(-sum_k w_k (b_ik - b_jk)^2 / tau^2), row-major, in double.
std::vector<double> box_graph(const std::vector<float>& boxes, double temperature);

// The batch's OGA loss; student[b] and teacher[b] are frame b. features of both must have the same
// width and dtype (f32 in training, f64 in the gradient check).
OgaTerms oga_loss(const std::vector<OgaObjects>& student, const std::vector<OgaObjects>& teacher,
                  const OgaOptions& opt);

}  // namespace lsf::det
