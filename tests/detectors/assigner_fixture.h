// Hand-made inputs shared by the target-assigner tests (test_anchor_head.cpp, test_roi_head.cpp and
// the ignored-label cases of test_cross_domain.cpp): a 4 x 4 anchor map of 1 m cells (range 0..4 m,
// stride 1, centres at 0.5 + i), anchors 2 x 1 x 1.5 m at headings 0 and 1.57, and one frame of ROIs.
#pragma once
#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "detectors/config/config.h"
#include "detectors/roi_heads/target_assigner/proposal_target_layer.h"
#include "lib/sparse/grid_info.h"

namespace lsf::det::test {

inline AnchorGeneratorConfig tiny_anchor(const std::string& cls, double matched, double unmatched) {
    AnchorGeneratorConfig a;
    a.class_name = cls;
    a.anchor_sizes = {{2.0, 1.0, 1.5}};
    a.anchor_rotations = {0, 1.57};
    a.anchor_bottom_heights = {-1.0};
    a.align_center = true;
    a.feature_map_stride = 1;
    a.matched_threshold = matched;
    a.unmatched_threshold = unmatched;
    return a;
}
inline const sparse::GridInfo kTinyGrid = sparse::make_grid_info({0, 0, -3, 4, 4, 1}, {1, 1, 0.1}, 1);
// Flat anchor index of cell (y, x), rotation a, with A anchors per cell.
inline int64_t idx(int y, int x, int a, int A = 2) { return (int64_t(y) * 4 + x) * A + a; }

// One frame of ROIs (x, y, z, l, w, h, yaw each), zero-padded to `pad_to` rows, score 0, label 1.
inline Rois one_frame_rois(const std::vector<std::vector<float>>& boxes, int pad_to) {
    Rois r;
    r.batch = 1;
    r.num_rois = pad_to;
    r.boxes.assign(size_t(pad_to) * 7, 0.f);
    r.scores.assign(size_t(pad_to), 0.f);
    r.labels.assign(size_t(pad_to), 1);
    for (size_t i = 0; i < boxes.size(); ++i) std::copy(boxes[i].begin(), boxes[i].end(), r.boxes.begin() + long(i) * 7);
    r.count = {int64_t(boxes.size())};
    return r;
}

}  // namespace lsf::det::test
