// PA-AUG, part-aware augmentation (Choi, Song, Kwak, IROS 2021; sky77764/pa-aug.pytorch@078a294;
// docs/method.md). Each GT box is split into parts in its own frame: Car 8 (2 x 2 x 2 octants at
// the edge midpoints), Pedestrian / Cyclist 4 (2 along the length x 2 in height; project
// decision, the paper does not say which axes). Operators, in this order, skipped for boxes with
// x > 100 m:
//   dropout  per box with p: remove all points of `dropout_parts` random parts; a box that had
//            points and is left empty is removed from the GT;
//   swap     per box with p: one random non-empty part takes the points of the same part of another
//            same-class box (through normalised box coordinates), replacing its own;
//   mix      as swap, but the points are added to the part's own;
//   sparse   per part with p: a part with more than `sparse_points` points keeps that many,
//            chosen by farthest-point sampling (first point = the part's first in file order);
//   jitter   per part with p: Gaussian noise of std `jitter_sigma` (m) on its points, kept inside the
//            part (off in the public default);
//   noise    per part of a non-empty box with p: add `noise_points` uniform points inside the part.
// The public default string dropout_p02_swap_p02_mix_p02_sparse40_p01_noise10_p01 is the default.
#pragma once
#include "lib/augment/aug_frame.h"
#include "lib/core/rng.h"

namespace lsf::augment {

struct PartAwareConfig {
    double dropout_p = 0.2;
    int dropout_parts = 1;
    double swap_p = 0.2;
    double mix_p = 0.2;
    double sparse_p = 0.1;
    int sparse_points = 40;
    double jitter_p = 0.0;
    double jitter_sigma = 0.02;
    double noise_p = 0.1;
    int noise_points = 10;
    double max_x = 100.0;
};

// Number of parts of a class (8 for Car and other vehicles, 4 for Pedestrian / Cyclist).
int part_count(const std::string& name);
// Part index of a point given in normalised box coordinates u, v, w in [0, 1] (length, width, height).
int part_of(const std::string& name, double u, double v, double w);

void part_aware_augment(const PartAwareConfig& cfg, Rng& rng, AugFrame* f);

// The pa-aug string form (PA-AUG-MD3D's `pa_aug` augmentor, key EXP_NAME), read as upstream's
// interpret_pa_aug_param: '_'-separated operator tokens dropout[N] swap[N] mix[N] sparse[N]
// noise[N] jitter[D] distance[N], each optionally followed by its probability pXY (X.Y) or pXYZ
// (X.YZ), default p 1; a bare count is 1, a bare jitter 0.1, jitterD... = D / 10^(digits - 1);
// operators not named get probability 0. Stricter than upstream: an unknown or repeated token, a
// probability of another digit count, `random` (random partitions) and swap / mix counts other than
// 1 are errors (lsf::Error saying which token).
PartAwareConfig part_aware_config_from_string(const std::string& s);

}  // namespace lsf::augment
