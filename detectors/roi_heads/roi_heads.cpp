// build_roi_head: see roi_heads.h.
#include "detectors/roi_heads/roi_heads.h"

#include "detectors/roi_heads/pvrcnn_head.h"
#include "detectors/roi_heads/second_head.h"

namespace lsf::det {

std::shared_ptr<RoIHeadTemplate> build_roi_head(const RoiHeadConfig& cfg, const sparse::GridInfo& grid,
                                                int64_t point_feature_channels, Rng& rng) {
    if (cfg.name == "SECONDHead") return std::make_shared<SECONDHead>(cfg, grid, rng);
    if (cfg.name == "PVRCNNHead") return std::make_shared<PVRCNNHead>(cfg, point_feature_channels, rng);
    LSF_FAIL("MODEL.ROI_HEAD NAME '%s' is not implemented (SECONDHead, PVRCNNHead)", cfg.name.c_str());
}

}  // namespace lsf::det
