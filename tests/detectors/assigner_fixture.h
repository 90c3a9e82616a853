// The hand-made anchor map shared by the target-assigner tests (test_anchor_head.cpp and the
// ignored-label cases of test_cross_domain.cpp): a 4 x 4 map of 1 m cells (range 0..4 m, stride 1,
// centres at 0.5 + i), anchors 2 x 1 x 1.5 m at headings 0 and 1.57.
#pragma once
#include <cstdint>
#include <string>

#include "detectors/config/config.h"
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

}  // namespace lsf::det::test
