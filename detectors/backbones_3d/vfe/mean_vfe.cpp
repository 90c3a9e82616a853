// MeanVFE::forward: see mean_vfe.h.
#include "detectors/backbones_3d/vfe/mean_vfe.h"

namespace lsf::det {

VoxelFeatures MeanVFE::forward(const std::vector<const sparse::Voxels*>& frames) const {
    LSF_CHECK(!frames.empty(), "MeanVFE: empty batch");
    for (size_t b = 0; b < frames.size(); ++b)
        LSF_CHECK(frames[b]->num_features == num_point_features_, "MeanVFE: frame %zu has %d point features, expected %d",
                  b, frames[b]->num_features, num_point_features_);
    std::vector<float> f;
    std::vector<int32_t> c;
    sparse::batch_voxels(frames, &f, &c);
    VoxelFeatures out;
    const int64_t M = int64_t(c.size() / 4);
    out.features = Tensor::from_vector<float>(f, {M, num_point_features_});
    out.coords = Tensor::from_vector<int32_t>(c, {M, 4});
    out.batch_size = int(frames.size());
    return out;
}

}  // namespace lsf::det
