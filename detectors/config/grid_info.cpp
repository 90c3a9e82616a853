// grid_info, bev_backbone_factor, bev_deblock_sizes: see grid_info.h.
#include "detectors/config/grid_info.h"

#include "detectors/backbones_3d/spconv_backbone.h"
#include "detectors/config/config.h"
#include "lib/core/check.h"

namespace lsf::det {

int bev_backbone_factor(const BaseBEVBackboneConfig& b, std::string* why) {
    const size_t n = b.layer_strides.size();
    if (n == 0 || b.upsample_strides.size() != n) {
        *why = "LAYER_STRIDES and UPSAMPLE_STRIDES need one entry per level";
        return 0;
    }
    int stride = 1, factor = 0;
    for (size_t i = 0; i < n; ++i) {
        if (b.layer_strides[i] < 1 || b.upsample_strides[i] < 1) {
            *why = "strides must be >= 1";
            return 0;
        }
        stride *= b.layer_strides[i];
        if (stride % b.upsample_strides[i] != 0) {
            *why = "UPSAMPLE_STRIDES[" + std::to_string(i) + "] = " + std::to_string(b.upsample_strides[i]) +
                   " does not divide the stride " + std::to_string(stride) + " of level " + std::to_string(i);
            return 0;
        }
        const int f = stride / b.upsample_strides[i];
        if (factor != 0 && f != factor) {
            *why = "deblocks must all reach the same resolution (level " + std::to_string(i) + " is at 1/" +
                   std::to_string(f) + ", level 0 at 1/" + std::to_string(factor) + ")";
            return 0;
        }
        factor = f;
    }
    return factor;
}

std::vector<std::array<int64_t, 2>> bev_deblock_sizes(const BaseBEVBackboneConfig& b, int64_t w, int64_t h) {
    LSF_CHECK(b.layer_strides.size() == b.upsample_strides.size(), "bev_deblock_sizes: %zu LAYER_STRIDES, %zu "
              "UPSAMPLE_STRIDES", b.layer_strides.size(), b.upsample_strides.size());
    std::vector<std::array<int64_t, 2>> out;
    for (size_t i = 0; i < b.layer_strides.size(); ++i) {
        const int64_t s = b.layer_strides[i], up = b.upsample_strides[i];
        w = (w - 1) / s + 1, h = (h - 1) / s + 1;  // (n + 2 * 1 - 3) / s + 1
        out.push_back({w * up, h * up});
    }
    return out;
}

sparse::GridInfo grid_info(const DetectorConfig& cfg) {
    const std::vector<double>& r = cfg.data_config.point_cloud_range;
    const std::vector<double>& v = voxel_processor(cfg).voxel_size;
    LSF_CHECK(r.size() == 6 && v.size() == 3, "config %s: POINT_CLOUD_RANGE needs 6 and VOXEL_SIZE 3 values",
              cfg.source_file.c_str());
    std::string why;
    const int factor = bev_backbone_factor(cfg.model.backbone_2d, &why);
    LSF_CHECK(factor > 0, "config %s: MODEL.BACKBONE_2D: %s", cfg.source_file.c_str(), why.c_str());
    const sparse::Int3 s3 = VoxelBackBone8x::stride();
    LSF_CHECK(s3[1] == s3[2], "VoxelBackBone8x: y stride %d != x stride %d", s3[1], s3[2]);
    return sparse::make_grid_info({r[0], r[1], r[2], r[3], r[4], r[5]}, {v[0], v[1], v[2]}, s3[2] * factor);
}

}  // namespace lsf::det
