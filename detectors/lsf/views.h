// The candidate views of one frame (LSF paper Sec. IV-A, BDS; docs/method.md): the student
// candidates are beam-downsampled copies of the full scan, named by their beam count with '^' for
// "every 2nd point per kept beam" (the paper's 32* / 16*; stored as 32^ / 16^ by 3DOD-LSF):
// Waymo-like ['64', '32', '16^'], KITTI-like ['64', '32', '32^', '16', '16^']. The downsampling
// itself is lib/beams (LiDAR-Distillation downsample_utils.py). One global augmentation is drawn
// once and replayed on the teacher view and every candidate (3DOD-LSF datasets/__init__.py).
#pragma once
#include <string>
#include <vector>

#include "lib/augment/global.h"
#include "lib/beams/beams.h"

namespace lsf::det {

struct CandidateDensity {
    std::string name;  // as written: "32^"
    int beams = 64;    // target beam count
    bool halve = false;  // '^': every 2nd point of each kept beam (bin_ratio 2)
};

// "<beams>" or "<beams>^", beams an integer in [1, 256]; anything else throws naming it.
CandidateDensity parse_candidate(const std::string& name);
// A non-empty list without duplicates; errors name the bad entry and its index.
std::vector<CandidateDensity> parse_candidates(const std::vector<std::string>& names);

// The K views of one frame: downsample_beams(pc, labels, labels.beams / beams, halve ? 2 : 1) per
// candidate (a candidate with all the source's beams and no '^' is the full cloud). Each view's
// ring is renumbered (lib/beams). Throws when labels.beams is not a multiple of a candidate's
// beam count.
std::vector<PointCloud> make_candidate_views(const PointCloud& pc, const beams::BeamLabels& labels,
                                             const std::vector<CandidateDensity>& candidates);

// Draws the global augmentation once (augment::draw_global) and applies it to the teacher view
// and to every candidate view (points and boxes); returns the drawn record.
augment::GlobalParams augment_views_synced(const augment::GlobalAugConfig& cfg, Rng& rng, augment::AugFrame* teacher,
                                           std::vector<augment::AugFrame>* candidates);

}  // namespace lsf::det
