// RBRS, random beam re-sampling (DTS, Hu et al. CVPR 2023; WoodwindHu/DTS@6a2c74c
// pcdet/datasets/augmentor/data_augmentor.py; docs/method.md). Beam labels come from
// lib/beams (ring field, else scan order, else K-means).
//   downsample: each beam b (ring index, 0 = top) is kept independently with probability
//               keep_prob[b] (a list, or a linear ramp from keep_prob_top to keep_prob_bottom);
//   upsample:   for each adjacent beam pair (b, b+1), with probability pair_p, every point of b is
//               paired with the point of b+1 nearest in azimuth; when |dphi| < max_dphi the midpoint
//               in (azimuth, elevation, range) is added (features averaged, ring of beam b).
// Boxes are untouched (no point moves, so points inside a box stay inside it), except that the
// downsample can then drop the boxes left with fewer than min_points_of_gt points (DTS
// FILTER_GT_BOXES / MIN_POINTS_OF_GT). Labels missing from the cloud come from K-means with
// kmeans_beams clusters (DTS BEAM).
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
    int kmeans_beams = 64;     // K-means clusters when the cloud has no ring field nor scan order
    int min_points_of_gt = 0;  // > 0: afterwards, boxes with fewer points inside are removed
};

struct BeamUpsampleConfig {
    double pair_p = 0.5;
    std::vector<double> pair_prob;  // per pair (b, b+1), index b; empty = pair_p for every pair
    double max_dphi = 0.03;         // rad
    beams::BeamMethod method = beams::BeamMethod::Auto;
    int kmeans_beams = 64;
};

// Returns the number of beams kept. The ring field is set to the beam labels used.
int random_beam_downsample(const BeamDownsampleConfig& cfg, Rng& rng, AugFrame* f);
// Returns the number of points added. The ring field is set (added points carry beam b).
int64_t random_beam_upsample(const BeamUpsampleConfig& cfg, Rng& rng, AugFrame* f);

}  // namespace lsf::augment
