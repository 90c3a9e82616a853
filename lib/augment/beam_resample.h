// RBRS, random beam re-sampling (DTS, Hu et al. CVPR 2023; WoodwindHu/DTS@6a2c74c
// pcdet/datasets/augmentor/data_augmentor.py; docs/method.md). Beam labels come from
// lib/beams (ring field, else scan order, else K-means).
//   downsample: each beam b (ring index, 0 = top) is kept independently with probability
//               keep_prob[b] (a list, or a linear ramp from keep_prob_top to keep_prob_bottom);
//   upsample:   for each adjacent beam pair (b, b+1), with probability pair_p, every point of b is
//               paired with the point of b+1 nearest in azimuth; when |dphi| < max_dphi the midpoint
//               in (azimuth, elevation, range) is added (features averaged, ring of beam b).
// Boxes are untouched: no point moves, so points inside a box stay inside it.
#pragma once
#include <vector>

#include "lib/augment/aug_frame.h"
#include "lib/beams/beams.h"
#include "lib/core/rng.h"

namespace lsf::augment {

struct BeamDownsampleConfig {
    std::vector<double> keep_prob;                         // per ring index; empty = the ramp below
    double keep_prob_top = 0.53, keep_prob_bottom = 0.15;  // DTS Waymo TOP rows 0 .. 63 (approximately)
    beams::BeamMethod method = beams::BeamMethod::Auto;
};

struct BeamUpsampleConfig {
    double pair_p = 0.5;
    double max_dphi = 0.03;  // rad
    beams::BeamMethod method = beams::BeamMethod::Auto;
};

// Returns the number of beams kept. The ring field is set to the beam labels used.
int random_beam_downsample(const BeamDownsampleConfig& cfg, Rng& rng, AugFrame* f);
// Returns the number of points added. The ring field is set (added points carry beam b).
int64_t random_beam_upsample(const BeamUpsampleConfig& cfg, Rng& rng, AugFrame* f);

}  // namespace lsf::augment
