// Random object rotation (ST3D augmentor_utils.rotate_objects, DTS data_augmentor.py
// random_object_rotation; docs/method.md): each GT box of `classes` is, with probability prob,
// turned about its own centre by a yaw noise r ~ U(lo, hi) together with its points; of `tries`
// draws the first whose turned box has BEV IoU 0 with every other box is used, else the box stays.
// Background points the turned box now covers are deleted (ST3D's mask xor). Heading is wrapped
// with limit_period(h, 0.5, 2 pi).
#pragma once
#include <array>
#include <string>
#include <vector>

#include "lib/augment/aug_frame.h"
#include "lib/core/rng.h"

namespace lsf::augment {

struct ObjectRotationConfig {
    double prob = 0.8;                                                       // per box
    std::array<double, 2> range{-0.78539816339744831, 0.78539816339744831};  // rad
    int tries = 50;
    std::vector<std::string> classes;  // boxes turned; empty = every box (the others still collide)
};

// Draws, in box order: one Bernoulli(prob) for every box, then for a selected box of `classes`
// up to `tries` uniforms. Returns the number of boxes turned.
int random_object_rotation(const ObjectRotationConfig& cfg, Rng& rng, AugFrame* f);

}  // namespace lsf::augment
