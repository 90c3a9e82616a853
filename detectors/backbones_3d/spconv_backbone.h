// VoxelBackBone8x (pcdet/models/backbones_3d/spconv_backbone.py; docs/detectors.md): conv_input
// (SubM 3^3) and four levels conv1..conv4 of post_act_blocks (SubM or strided SparseConv, no bias,
// BatchNorm1d eps 1e-3 momentum 0.01, ReLU), then conv_out (SparseConv (3,1,1) stride (2,1,1)).
// Module names match OpenPCDet's state_dict (conv2.0.0.weight, conv2.0.1.running_mean, ...);
// sparse weights are (K, C_in, C_out) (lib/sparse). Channels: BACKBONE_3D.NUM_FILTERS.
#pragma once
#include <memory>
#include <string>

#include "detectors/backbones_3d/vfe/mean_vfe.h"
#include "detectors/config/schema.h"
#include "lib/core/rng.h"
#include "lib/sparse/grid_info.h"
#include "lib/sparse/sparse_tensor.h"
#include "nn/layers.h"

namespace lsf::det {

// One spconv conv module: SubMConv3d or SparseConv3d with a (K, C_in, C_out) weight, no bias.
class SparseConvLayer : public nn::Module {
public:
    SparseConvLayer(bool subm, int64_t c_in, int64_t c_out, const sparse::ConvGeometry& geom, std::string indice_key,
                    Rng& rng);
    sparse::SparseTensor forward(const sparse::SparseTensor& x) const;
    bool subm;
    sparse::ConvGeometry geom;
    std::string indice_key;
    Tensor weight;
};

// SparseSequential(conv, BatchNorm1d, ReLU): children "0" (conv) and "1" (norm).
class SparseConvBlock : public nn::Module {
public:
    SparseConvBlock(bool subm, int64_t c_in, int64_t c_out, const sparse::ConvGeometry& geom,
                    const std::string& indice_key, Rng& rng);
    sparse::SparseTensor forward(const sparse::SparseTensor& x);

private:
    std::shared_ptr<SparseConvLayer> conv_;
    std::shared_ptr<nn::BatchNorm1d> norm_;
};

struct Backbone3dOutput {
    sparse::SparseTensor out;                          // conv_out: 128 ch, stride (8 z..., 8, 8)
    sparse::SparseTensor x_conv1, x_conv2, x_conv3, x_conv4;  // multi-scale features (PV-RCNN)
};

class VoxelBackBone8x : public nn::Module {
public:
    // The input sparse shape is grid.sparse_shape() = (z + 1, y, x), as OpenPCDet.
    VoxelBackBone8x(const Backbone3dConfig& cfg, int64_t input_channels, const sparse::GridInfo& grid, Rng& rng);
    // The strided convs conv2, conv3, conv4 (k 3, s 2; conv4 pads 0 in z) and conv_out ((3, 1, 1),
    // s (2, 1, 1)): the one place the backbone's downsampling is written down.
    static const sparse::ConvGeometry kDown, kDown4, kOut;
    // Total stride (z, y, x) of conv_out over the input: (16, 8, 8); y, x = the 3-D part of the BEV stride.
    static sparse::Int3 stride();
    // conv_out's sparse shape (z, y, x) for an input shape (spconv's output-size rule per conv).
    static sparse::Int3 output_shape(const sparse::Int3& input_shape);
    Backbone3dOutput forward(const VoxelFeatures& v);
    const sparse::Int3& sparse_shape() const { return sparse_shape_; }
    int64_t num_point_features() const { return out_channels_; }

private:
    int64_t input_channels_, out_channels_;
    sparse::Int3 sparse_shape_;
    std::shared_ptr<SparseConvBlock> conv_input_, conv_out_;
    std::shared_ptr<nn::ModuleList<SparseConvBlock>> conv_[4];
};

}  // namespace lsf::det
