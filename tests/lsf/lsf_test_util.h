// Shared helpers of the LSF tests: shared-ROI sets and random non-negative embeddings.
#pragma once
#include <cmath>
#include <vector>

#include "detectors/roi_heads/roi_head_template.h"
#include "lib/core/rng.h"
#include "tests/test_util.h"

namespace lsf::test {

// B frames x R boxes (x y z dx dy dz heading), count = R for every frame.
inline det::Rois make_rois(int64_t B, int64_t R, const std::vector<float>& boxes) {
    det::Rois r;
    r.batch = B;
    r.num_rois = R;
    r.boxes = boxes;
    r.scores.assign(size_t(B * R), 0.f);
    r.labels.assign(size_t(B * R), 1);
    r.count.assign(size_t(B), R);
    return r;
}

// Random boxes inside a 40 x 40 m window, headings in [-pi, pi).
inline det::Rois random_rois(int64_t B, int64_t R, uint64_t seed) {
    Rng rng(seed);
    std::vector<float> b;
    for (int64_t i = 0; i < B * R; ++i) {
        b.insert(b.end(), {float(rng.uniform(0, 40)), float(rng.uniform(-20, 20)), float(rng.uniform(-2, 0)),
                           float(rng.uniform(3, 5)), float(rng.uniform(1.5, 2.2)), float(rng.uniform(1.3, 1.8)),
                           float(rng.uniform(-M_PI, M_PI))});
    }
    return make_rois(B, R, b);
}

// |randn| + offset: post-ReLU-like embeddings (B * R, D) f64.
inline Tensor positive_embeddings(int64_t n, int64_t d, uint64_t seed, double offset = 0.05) {
    Tensor t = randn({n, d}, seed);
    double* p = t.data<double>();
    for (int64_t i = 0; i < t.numel(); ++i) p[i] = std::abs(p[i]) + offset;
    return t;
}

inline bool all_finite_and_zero(const Tensor& g) {
    const Tensor v = g.to(DType::f64);
    for (int64_t i = 0; i < v.numel(); ++i)
        if (v.data<double>()[i] != 0.0) return false;
    return true;
}

}  // namespace lsf::test
