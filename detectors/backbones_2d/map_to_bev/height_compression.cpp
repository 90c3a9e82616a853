// HeightCompression::forward: see height_compression.h.
#include "detectors/backbones_2d/map_to_bev/height_compression.h"

namespace lsf::det {

Tensor HeightCompression::forward(const sparse::SparseTensor& x) const {
    const int64_t c = x.channels() * x.spatial_shape[0];
    LSF_CHECK(c == cfg_.num_bev_features, "HeightCompression: %lld channels x depth %d = %lld != NUM_BEV_FEATURES %d",
              (long long)x.channels(), x.spatial_shape[0], (long long)c, cfg_.num_bev_features);
    return sparse::height_compression(x);
}

}  // namespace lsf::det
