// GERA, graph-based embedding relationship alignment (LSF paper Sec. IV-C; docs/method.md, GERA): the
// generalised-KL Gromov-Wasserstein discrepancy between the cosine graphs of the student's and the
// teacher's ROI embeddings, with the transport plan held fixed at T = R / sum(R), R = I + lambda D,
// D_im = 1 / (Delta_im + eps), Delta = centre + size + heading distance of the shared ROIs
// (3DOD-LSF gromovWasserstein with l_type 'KL'; Peyre, Cuturi, Solomon, ICML 2016).
// Per frame (compact form of the reference's cost matrix, a = student edge, b = teacher edge):
//   G = sum_ik [(a log(a + 1e-7) - a)_ik p_i p_k - a_ik M_ik] + sum_jl b_jl q_j q_l,
//   p = T 1, q = T^T 1, M = T log(b + 1e-7) T^T;   L_GERA = mean of G over the frames.
#pragma once
#include <vector>

#include "detectors/roi_heads/roi_head_template.h"
#include "lib/core/tensor.h"

namespace lsf::det {

struct GeraOptions {
    double lambda = 1.0;          // R = I + lambda D
    double eps = 1.0;             // D = 1 / (Delta + eps)
    bool normalize_plan = true;   // T = R / sum(R) (reference); false: T = R (paper's formula)
    bool wrap_heading = false;    // |r_i - r_m| wrapped to [0, pi] (false: raw difference, reference)
};

// Cosine graphs: f (B * R, D) frame-major -> (B, R, R), A_ij = <f_i, f_j> / max(|f_i| |f_j|, 1e-8).
// Differentiable (composite of lib/ops; |f| via safe_sqrt, so a zero row has a finite gradient).
Tensor cosine_graph(const Tensor& f, int64_t batch);

// The plan T of one frame (R, R) row-major from its R shared ROIs (boxes (R, 7), x y z dx dy dz
// heading), in double.
std::vector<double> gera_plan(const float* boxes, int64_t num_rois, const GeraOptions& opt);

// emb_s, emb_t (B * R, D) ROI embeddings on the shared ROIs (same order as rois), non-negative
// (post-ReLU: the log of a negative edge would be NaN; checked). emb_t is constant (detached).
// Returns the scalar L_GERA; the gradient flows to emb_s only.
Tensor gera_loss(const Tensor& emb_s, const Tensor& emb_t, const Rois& rois, const GeraOptions& opt = {});

}  // namespace lsf::det
