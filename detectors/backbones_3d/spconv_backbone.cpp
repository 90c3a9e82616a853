// VoxelBackBone8x and its spconv-style blocks: see spconv_backbone.h.
#include "detectors/backbones_3d/spconv_backbone.h"

#include <cmath>

#include "nn/init.h"

namespace lsf::det {

SparseConvLayer::SparseConvLayer(bool subm, int64_t c_in, int64_t c_out, const sparse::ConvGeometry& geom,
                                 std::string indice_key, Rng& rng)
    : nn::Module(subm ? "SubMConv3d" : "SparseConv3d"), subm(subm), geom(geom), indice_key(std::move(indice_key)) {
    const int K = geom.volume();
    weight = register_parameter("weight", Tensor::zeros({K, c_in, c_out}));
    const double bound = 1.0 / std::sqrt(double(K * c_in));  // kaiming_uniform_(a = sqrt 5), fan_in = K * C_in
    nn::uniform_(weight, -bound, bound, rng);
}

sparse::SparseTensor SparseConvLayer::forward(const sparse::SparseTensor& x) const {
    if (subm) return sparse::subm_conv3d(x, weight, Tensor(), geom.ksize, indice_key);
    return sparse::sparse_conv3d(x, weight, Tensor(), geom, indice_key);
}

SparseConvBlock::SparseConvBlock(bool subm, int64_t c_in, int64_t c_out, const sparse::ConvGeometry& geom,
                                 const std::string& indice_key, Rng& rng)
    : nn::Module("SparseSequential") {
    conv_ = register_module("0", std::make_shared<SparseConvLayer>(subm, c_in, c_out, geom, indice_key, rng));
    norm_ = register_module("1", std::make_shared<nn::BatchNorm1d>(c_out, 1e-3, 0.01));
}

sparse::SparseTensor SparseConvBlock::forward(const sparse::SparseTensor& x) {
    sparse::SparseTensor y = conv_->forward(x);
    nn::BatchNorm1d& bn = *norm_;
    y = sparse::sparse_batch_norm_relu(y, bn.weight, bn.bias, bn.running_mean, bn.running_var, bn.is_training(),
                                       bn.momentum, bn.eps);
    bn.track_batch();  // the batch_norm_relu op moved the running statistics
    return y;
}

VoxelBackBone8x::VoxelBackBone8x(const Backbone3dConfig& cfg, int64_t input_channels, const sparse::GridInfo& grid,
                                 Rng& rng)
    : nn::Module("VoxelBackBone8x"), input_channels_(input_channels) {
    LSF_CHECK(cfg.num_filters.size() == 5, "VoxelBackBone8x: NUM_FILTERS needs 5 values, got %zu", cfg.num_filters.size());
    const auto& f = cfg.num_filters;
    out_channels_ = f[4];
    sparse_shape_ = grid.sparse_shape();
    const sparse::ConvGeometry subm{{3, 3, 3}, {1, 1, 1}, {1, 1, 1}};
    const sparse::ConvGeometry &down = kDown, &down4 = kDown4, &out = kOut;
    conv_input_ = register_module("conv_input", std::make_shared<SparseConvBlock>(true, input_channels, f[0], subm, "subm1", rng));
    const char* names[4] = {"conv1", "conv2", "conv3", "conv4"};
    for (int level = 0; level < 4; ++level) {
        auto list = std::make_shared<nn::ModuleList<SparseConvBlock>>();
        const std::string k = std::to_string(level + 1);
        if (level == 0) {
            list->add(std::make_shared<SparseConvBlock>(true, f[0], f[0], subm, "subm1", rng));
        } else {
            list->add(std::make_shared<SparseConvBlock>(false, f[level - 1], f[level], level == 3 ? down4 : down,
                                                        "spconv" + k, rng));
            for (int j = 0; j < 2; ++j)
                list->add(std::make_shared<SparseConvBlock>(true, f[level], f[level], subm, "subm" + k, rng));
        }
        conv_[level] = register_module(names[level], list);
    }
    conv_out_ = register_module("conv_out", std::make_shared<SparseConvBlock>(false, f[3], f[4], out, "spconv_down2", rng));
}

Backbone3dOutput VoxelBackBone8x::forward(const VoxelFeatures& v) {
    LSF_CHECK(v.features.dim() == 2 && v.features.size(1) == input_channels_,
              "VoxelBackBone8x: expected voxel features (M, %lld), got %s", (long long)input_channels_,
              v.features.str().c_str());
    sparse::SparseTensor x = sparse::sparse_tensor(v.features, v.coords, sparse_shape_, v.batch_size);
    x = conv_input_->forward(x);
    sparse::SparseTensor* outs[4];
    Backbone3dOutput o;
    outs[0] = &o.x_conv1;
    outs[1] = &o.x_conv2;
    outs[2] = &o.x_conv3;
    outs[3] = &o.x_conv4;
    for (int level = 0; level < 4; ++level) {
        for (size_t j = 0; j < conv_[level]->size(); ++j) x = (*conv_[level])[j].forward(x);
        *outs[level] = x;
    }
    o.out = conv_out_->forward(x);
    return o;
}

}  // namespace lsf::det
