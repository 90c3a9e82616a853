// The anchors of an anchor head in prediction order (OpenPCDet AnchorHeadTemplate.generate_anchors
// with AnchorGenerator, anchor_generator.py; docs/detectors.md): for every BEV location (y, x) the
// A = sum over classes of (#sizes x #rotations) anchors, class-major, then size, then rotation, so
// anchor i = (y * W + x) * A + a lines up with the head's permuted (B, H, W, A * C) outputs.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "detectors/config/schema.h"
#include "lib/sparse/grid_info.h"

namespace lsf::det {

struct AnchorSet {
    int nx = 0, ny = 0;                // BEV feature map width (x) and height (y)
    int num_anchors_per_location = 0;  // A
    std::vector<float> anchors;        // (ny * nx * A, 7) x y z dx dy dz heading
    std::vector<int> slot_class;       // (A) 0-based class of each per-location slot
    int64_t count() const { return int64_t(anchors.size() / 7); }
    const float* anchor(int64_t i) const { return anchors.data() + i * 7; }
};

// The anchors tile grid.bev_size over grid.point_cloud_range; every class's feature_map_stride must be
// grid.bev_stride (validate_config says so with the config keys).
AnchorSet build_anchor_set(const AnchorHeadConfig& head, const std::vector<std::string>& class_names,
                           const sparse::GridInfo& grid);

}  // namespace lsf::det
