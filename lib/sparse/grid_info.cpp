// make_grid_info: see grid_info.h.
#include "lib/sparse/grid_info.h"

#include <cmath>
#include <limits>

#include "lib/core/check.h"

namespace lsf::sparse {

std::array<double, 3> grid_cells_exact(const std::array<double, 6>& r, const std::array<double, 3>& v) {
    std::array<double, 3> q{};
    for (int a = 0; a < 3; ++a) {
        LSF_CHECK(std::isfinite(v[a]) && v[a] > 0, "VOXEL_SIZE[%d] = %g must be > 0", a, v[a]);
        LSF_CHECK(std::isfinite(r[a]) && std::isfinite(r[a + 3]) && r[a + 3] > r[a],
                  "POINT_CLOUD_RANGE axis %d is empty (%g .. %g)", a, r[a], r[a + 3]);
        q[a] = (r[a + 3] - r[a]) / v[a];
    }
    return q;
}

GridInfo make_grid_info(const std::array<double, 6>& range, const std::array<double, 3>& voxel, int bev_stride) {
    LSF_CHECK(bev_stride >= 1, "grid: BEV stride %d must be >= 1", bev_stride);
    const std::array<double, 3> q = grid_cells_exact(range, voxel);
    GridInfo g;
    g.point_cloud_range = range;
    g.voxel_size = voxel;
    g.bev_stride = bev_stride;
    const char* axis = "xyz";
    for (int a = 0; a < 3; ++a) {
        const double n = std::round(q[a]);
        LSF_CHECK(n >= 1 && n < double(std::numeric_limits<int32_t>::max()),
                  "grid: %g voxels on axis %c (range %g / voxel %g) is out of [1, 2^31)", n, axis[a],
                  range[a + 3] - range[a], voxel[a]);
        g.grid_size[size_t(a)] = int32_t(n);
    }
    g.bev_size = {g.grid_size[0] / bev_stride, g.grid_size[1] / bev_stride};
    return g;
}

}  // namespace lsf::sparse
