// RBRS (beam_resample.h).
#include "lib/augment/beam_resample.h"

#include <algorithm>
#include <cmath>

#include "lib/core/check.h"
#include "lib/geometry/transforms.h"

namespace lsf::augment {

int random_beam_downsample(const BeamDownsampleConfig& cfg, Rng& rng, AugFrame* f) {
    beams::BeamLabels l = beams::label_beams(f->points, cfg.method, cfg.kmeans_beams);
    const int B = l.beams;
    LSF_CHECK(cfg.keep_prob.empty() || int(cfg.keep_prob.size()) >= B,
              "beam downsample: keep_prob lists %zu beams, the cloud has %d", cfg.keep_prob.size(), B);
    std::vector<uint8_t> beam_kept(static_cast<size_t>(B));
    int kept = 0;
    for (int b = 0; b < B; ++b) {
        double p = cfg.keep_prob.empty()
                       ? cfg.keep_prob_top + (B > 1 ? (cfg.keep_prob_bottom - cfg.keep_prob_top) * b / (B - 1) : 0.0)
                       : cfg.keep_prob[size_t(b)];
        beam_kept[size_t(b)] = rng.bernoulli(p);
        kept += beam_kept[size_t(b)];
    }
    f->points.ring = l.ring;
    std::vector<uint8_t> keep(l.ring.size());
    for (size_t i = 0; i < keep.size(); ++i) keep[i] = beam_kept[l.ring[i]];
    filter_points(&f->points, keep);
    if (cfg.min_points_of_gt > 0 && !f->boxes.empty()) {
        const std::vector<int> count =
            count_points_in_boxes(f->points.data.data(), size_t(f->points.size()), size_t(f->points.dim), f->boxes);
        std::vector<uint8_t> box_keep(f->boxes.size());
        for (size_t j = 0; j < box_keep.size(); ++j) box_keep[j] = count[j] >= cfg.min_points_of_gt;
        filter_boxes(f, box_keep);
    }
    return kept;
}

int64_t random_beam_upsample(const BeamUpsampleConfig& cfg, Rng& rng, AugFrame* f) {
    PointCloud& pc = f->points;
    beams::BeamLabels l = beams::label_beams(pc, cfg.method, cfg.kmeans_beams);
    const int B = l.beams;
    const int dim = pc.dim;
    LSF_CHECK(cfg.pair_prob.empty() || int(cfg.pair_prob.size()) >= B - 1,
              "beam upsample: the pair probabilities list %zu pairs, the cloud has %d beams", cfg.pair_prob.size(), B);
    // Per beam: (azimuth, index) sorted by azimuth.
    std::vector<std::vector<std::pair<double, int64_t>>> per(static_cast<size_t>(B));
    for (int64_t i = 0; i < pc.size(); ++i) {
        const float* p = pc.point(i);
        per[l.ring[size_t(i)]].emplace_back(std::atan2(double(p[1]), double(p[0])), i);
    }
    for (auto& v : per) std::sort(v.begin(), v.end());
    std::vector<float> added;
    std::vector<uint8_t> added_ring;
    for (int b = 0; b + 1 < B; ++b) {
        if (!rng.bernoulli(cfg.pair_prob.empty() ? cfg.pair_p : cfg.pair_prob[size_t(b)])) continue;
        const auto& nxt = per[size_t(b) + 1];
        if (nxt.empty()) continue;
        for (const auto& [phi, i] : per[size_t(b)]) {
            auto it = std::lower_bound(nxt.begin(), nxt.end(), std::make_pair(phi, int64_t(-1)));
            int64_t best = -1;
            double bd = 1e9, bphi = 0;
            for (auto c : {it, it == nxt.begin() ? nxt.end() - 1 : it - 1}) {  // neighbours, with the wrap
                if (c == nxt.end()) c = nxt.begin();
                double d = std::fabs(std::remainder(c->first - phi, 2 * M_PI));
                if (d < bd) {
                    bd = d;
                    best = c->second;
                    bphi = c->first;
                }
            }
            if (best < 0 || bd >= cfg.max_dphi) continue;
            const float *p = pc.point(i), *q = pc.point(best);
            double r1 = std::sqrt(double(p[0]) * p[0] + double(p[1]) * p[1] + double(p[2]) * p[2]);
            double r2 = std::sqrt(double(q[0]) * q[0] + double(q[1]) * q[1] + double(q[2]) * q[2]);
            double t1 = std::asin(p[2] / std::max(r1, 1e-9)), t2 = std::asin(q[2] / std::max(r2, 1e-9));
            double az = phi + 0.5 * std::remainder(bphi - phi, 2 * M_PI), el = 0.5 * (t1 + t2), r = 0.5 * (r1 + r2);
            added.push_back(float(r * std::cos(el) * std::cos(az)));
            added.push_back(float(r * std::cos(el) * std::sin(az)));
            added.push_back(float(r * std::sin(el)));
            for (int c = 3; c < dim; ++c) added.push_back(0.5f * (p[c] + q[c]));
            added_ring.push_back(uint8_t(b));
        }
    }
    pc.ring = l.ring;
    pc.data.insert(pc.data.end(), added.begin(), added.end());
    pc.ring.insert(pc.ring.end(), added_ring.begin(), added_ring.end());
    return int64_t(added_ring.size());
}

}  // namespace lsf::augment
