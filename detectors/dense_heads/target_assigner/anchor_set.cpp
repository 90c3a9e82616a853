// build_anchor_set: see anchor_set.h. The per-class grids come from lib/geometry/anchors.h.
#include "detectors/dense_heads/target_assigner/anchor_set.h"

#include <algorithm>

#include "lib/core/check.h"
#include "lib/geometry/anchors.h"

namespace lsf::det {

AnchorSet build_anchor_set(const AnchorHeadConfig& head, const std::vector<std::string>& class_names,
                           const sparse::GridInfo& grid) {
    const std::array<double, 6>& range = grid.point_cloud_range;
    AnchorSet set;
    set.nx = grid.bev_size[0];
    set.ny = grid.bev_size[1];
    std::vector<std::vector<float>> per_class;
    std::vector<int> per_class_a;
    for (const AnchorGeneratorConfig& g : head.anchor_generator_config) {
        const auto it = std::find(class_names.begin(), class_names.end(), g.class_name);
        LSF_CHECK(it != class_names.end(), "anchors: class '%s' is not in CLASS_NAMES", g.class_name.c_str());
        LSF_CHECK(g.anchor_bottom_heights.size() == 1, "anchors: %s: one anchor_bottom_heights value expected",
                  g.class_name.c_str());
        AnchorConfig ac;
        for (const auto& s : g.anchor_sizes) {
            LSF_CHECK(s.size() == 3, "anchors: %s: anchor_sizes entries need 3 values", g.class_name.c_str());
            ac.sizes.push_back({s[0], s[1], s[2]});
        }
        ac.rotations = g.anchor_rotations;
        ac.bottom_heights = g.anchor_bottom_heights;
        ac.align_center = g.align_center;
        LSF_CHECK(g.feature_map_stride == grid.bev_stride, "anchors: %s: feature_map_stride %d, the BEV stride is %d",
                  g.class_name.c_str(), g.feature_map_stride, grid.bev_stride);
        per_class.push_back(generate_anchors(range, set.nx, set.ny, ac));
        const int a = int(ac.sizes.size() * ac.rotations.size());
        per_class_a.push_back(a);
        for (int k = 0; k < a; ++k) set.slot_class.push_back(int(it - class_names.begin()));
        set.num_anchors_per_location += a;
    }
    LSF_CHECK(set.num_anchors_per_location > 0, "anchors: ANCHOR_GENERATOR_CONFIG is empty");
    const int64_t cells = int64_t(set.nx) * set.ny;
    set.anchors.resize(size_t(cells * set.num_anchors_per_location * 7));
    float* out = set.anchors.data();
    for (int64_t cell = 0; cell < cells; ++cell)  // interleave the classes per location
        for (size_t c = 0; c < per_class.size(); ++c) {
            const float* src = per_class[c].data() + cell * per_class_a[c] * 7;
            out = std::copy(src, src + per_class_a[c] * 7, out);
        }
    return set;
}

}  // namespace lsf::det
