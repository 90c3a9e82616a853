// HeightCompression (pcdet/models/backbones_2d/map_to_bev/height_compression.py; docs/detectors.md):
// the conv_out sparse tensor densified to (B, C, D, H, W) and reshaped to (B, C*D, H, W), BEV
// channel = c * D + z. No parameters; the op is lib/sparse (height_compression).
#pragma once
#include "detectors/config/schema.h"
#include "lib/sparse/sparse_tensor.h"
#include "nn/module.h"

namespace lsf::det {

class HeightCompression : public nn::Module {
public:
    explicit HeightCompression(const MapToBevConfig& cfg) : nn::Module("HeightCompression"), cfg_(cfg) {}
    // (B, NUM_BEV_FEATURES, H, W) spatial_features; checks C * D == NUM_BEV_FEATURES.
    Tensor forward(const sparse::SparseTensor& encoded) const;
    int64_t num_bev_features() const { return cfg_.num_bev_features; }

private:
    MapToBevConfig cfg_;
};

}  // namespace lsf::det
