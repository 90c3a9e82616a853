// Confidence-based selection (selection.h), after 3DOD-LSF confident_selection.
#include "detectors/lsf/selection.h"

#include "lib/core/check.h"
#include "lib/geometry/iou.h"

namespace lsf::det {

double frame_confidence(const Detections& pred, const GtBoxes& gt, double iou_thresh) {
    LSF_CHECK(pred.scores.size() == pred.boxes.size(), "frame_confidence: %zu scores for %zu boxes",
              pred.scores.size(), pred.boxes.size());
    LSF_CHECK(gt.boxes.size() % 7 == 0, "frame_confidence: %zu GT values, not (G, 7)", gt.boxes.size());
    int64_t g = int64_t(gt.boxes.size() / 7);
    auto zero_row = [&](int64_t k) {
        for (int c = 0; c < 7; ++c)
            if (gt.boxes[size_t(k * 7 + c)] != 0.f) return false;
        return true;
    };
    while (g > 0 && zero_row(g - 1)) --g;  // zero-padded rows at the end
    if (g == 0 || pred.boxes.empty()) return 0.0;
    std::vector<Box3D> gts(static_cast<size_t>(g));
    for (int64_t k = 0; k < g; ++k) {
        const float* b = gt.boxes.data() + k * 7;
        gts[size_t(k)] = Box3D{b[0], b[1], b[2], b[3], b[4], b[5], b[6]};
    }
    const std::vector<double> iou = iou_matrix(pred.boxes, gts, IouKind::k3d);  // (P, G)
    double sum = 0;
    int64_t kept = 0;
    for (size_t i = 0; i < pred.boxes.size(); ++i) {
        double best = 0;
        for (int64_t k = 0; k < g; ++k) best = std::max(best, iou[i * size_t(g) + size_t(k)]);
        if (best > iou_thresh) {
            sum += pred.scores[i];
            ++kept;
        }
    }
    return kept ? sum / double(kept) : 0.0;
}

double candidate_confidence(const std::vector<Detections>& preds, const std::vector<GtBoxes>& gt, double iou_thresh) {
    LSF_CHECK(!preds.empty() && preds.size() == gt.size(), "candidate_confidence: %zu prediction frames, %zu GT frames",
              preds.size(), gt.size());
    double s = 0;
    for (size_t i = 0; i < preds.size(); ++i) s += frame_confidence(preds[i], gt[i], iou_thresh);
    return s / double(preds.size());
}

Selection select_by_confidence(const std::vector<double>& confidence, std::vector<int64_t>* counts) {
    const size_t K = confidence.size();
    LSF_CHECK(K >= 1 && counts && counts->size() == K, "select_by_confidence: %zu confidences, %zu counts", K,
              counts ? counts->size() : size_t(0));
    Selection s;
    s.confidence = confidence;
    double total = 0;
    for (int64_t c : *counts) total += double(std::max<int64_t>(c, 1));
    s.weighted.resize(K);
    for (size_t k = 0; k < K; ++k) {
        s.weighted[k] = confidence[k] * (double(std::max<int64_t>((*counts)[k], 1)) / total);
        if (s.weighted[k] < s.weighted[size_t(s.selected)]) s.selected = int(k);
    }
    int at_min = 0;
    for (double w : s.weighted) at_min += w == s.weighted[size_t(s.selected)];
    s.tie = at_min > 1;
    ++(*counts)[size_t(s.selected)];
    return s;
}

Selection select_random(int num_candidates, Rng& rng, std::vector<int64_t>* counts) {
    LSF_CHECK(num_candidates >= 1 && counts && int64_t(counts->size()) == num_candidates,
              "select_random: %d candidates, %zu counts", num_candidates, counts ? counts->size() : size_t(0));
    Selection s;
    s.selected = int(rng.below(uint64_t(num_candidates)));
    ++(*counts)[size_t(s.selected)];
    return s;
}

}  // namespace lsf::det
