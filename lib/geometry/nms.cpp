// Greedy rotated-BEV NMS with top-k before/after, class-agnostic and class-wise (see nms.h).
// OpenPCDet model_nms_utils.py + ops/iou3d_nms (nms_gpu / nms_normal_gpu).
#include "lib/geometry/nms.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include "lib/core/check.h"
#include "lib/geometry/iou.h"

namespace lsf {

double iou_bev_axis_aligned(const Box3D& a, const Box3D& b) {
    const double ix = std::min(a.x + a.l / 2, b.x + b.l / 2) - std::max(a.x - a.l / 2, b.x - b.l / 2);
    const double iy = std::min(a.y + a.w / 2, b.y + b.w / 2) - std::max(a.y - a.w / 2, b.y - b.w / 2);
    const double inter = std::max(0.0, ix) * std::max(0.0, iy);
    return inter / std::max(a.l * a.w + b.l * b.w - inter, 1e-6);
}

std::vector<int> nms_bev(const std::vector<Box3D>& boxes, const std::vector<double>& scores,
                         const NmsConfig& cfg) {
    LSF_CHECK(boxes.size() == scores.size(), "nms_bev: %zu boxes but %zu scores", boxes.size(),
              scores.size());
    std::vector<int> order;
    order.reserve(boxes.size());
    for (size_t i = 0; i < boxes.size(); ++i)
        if (scores[i] >= cfg.score_thresh) order.push_back(static_cast<int>(i));
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return scores[a] > scores[b]; });
    if (cfg.pre_max >= 0 && static_cast<int>(order.size()) > cfg.pre_max) order.resize(cfg.pre_max);

    const size_t n = order.size();
    // BEV circumscribed radius per candidate, for a cheap disjointness test.
    std::vector<double> rad(n);
    for (size_t k = 0; k < n; ++k) {
        const Box3D& b = boxes[order[k]];
        rad[k] = cfg.rotated ? std::hypot(b.l, b.w) / 2 : 0.0;
    }
    std::vector<char> removed(n, 0);
    std::vector<int> keep;
    for (size_t k = 0; k < n; ++k) {
        if (removed[k]) continue;
        keep.push_back(order[k]);
        if (cfg.post_max >= 0 && static_cast<int>(keep.size()) >= cfg.post_max) break;
        const Box3D& a = boxes[order[k]];
        for (size_t m = k + 1; m < n; ++m) {
            if (removed[m]) continue;
            const Box3D& b = boxes[order[m]];
            double iou;
            if (cfg.rotated) {
                const double dx = a.x - b.x, dy = a.y - b.y, r = rad[k] + rad[m];
                if (dx * dx + dy * dy >= r * r) continue;
                iou = iou_bev(a, b);
            } else {
                iou = iou_bev_axis_aligned(a, b);
            }
            if (iou > cfg.iou_thresh) removed[m] = 1;
        }
    }
    return keep;
}

std::vector<int> nms_class_wise(const std::vector<Box3D>& boxes, const std::vector<double>& scores,
                                const std::vector<int>& labels, const NmsConfig& cfg) {
    LSF_CHECK(boxes.size() == scores.size() && boxes.size() == labels.size(),
              "nms_class_wise: %zu boxes, %zu scores, %zu labels", boxes.size(), scores.size(),
              labels.size());
    std::map<int, std::vector<int>> groups;
    for (size_t i = 0; i < boxes.size(); ++i) groups[labels[i]].push_back(static_cast<int>(i));
    std::vector<int> keep;
    for (const auto& [label, idx] : groups) {
        std::vector<Box3D> b;
        std::vector<double> s;
        for (int i : idx) {
            b.push_back(boxes[i]);
            s.push_back(scores[i]);
        }
        for (int k : nms_bev(b, s, cfg)) keep.push_back(idx[k]);
    }
    std::stable_sort(keep.begin(), keep.end(), [&](int a, int b) {
        return scores[a] > scores[b] || (scores[a] == scores[b] && a < b);
    });
    return keep;
}

}  // namespace lsf
