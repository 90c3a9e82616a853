// SparseTensor and the differentiable sparse ops on it (spconv's SparseConvTensor, SubMConv3d,
// SparseConv3d, SparseInverseConv3d, .dense(); OpenPCDet's HeightCompression; docs/detectors.md).
// Features are an autograd Tensor, so gradients flow from the dense BEV part back through
// HeightCompression and every sparse conv into the voxel features. Kernel maps are cached per
// indice_key in a cache shared by all tensors derived from one input (one cache per batch), so the
// SubM layers of a level build their map once and backward reuses it; an inverse conv finds the
// map of the strided conv that used the same key. Weights: (K, C_in, C_out), docs/sparse.md.
#pragma once
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "lib/core/tensor.h"
#include "lib/sparse/kernel_map.h"

namespace lsf::sparse {

// One indice_key's kernel map and the input side an inverse conv needs to restore.
struct IndiceEntry {
    std::shared_ptr<const KernelMap> map;
    Tensor in_indices;       // (n_in, 4) i32 coordinates of the map's input side
    Tensor out_indices;      // (n_out, 4) i32 coordinates of its output side
    GridShape in_shape, out_shape;
    bool subm = false;
    ConvGeometry geom;
};
struct IndiceCache {
    std::map<std::string, IndiceEntry> entries;
};

struct SparseTensor {
    Tensor features;          // (M, C) f32 (or f64 for gradient checks), rows = active voxels
    Tensor indices;           // (M, 4) i32 (b, z, y, x), unique, inside (batch, spatial_shape)
    Int3 spatial_shape{1, 1, 1};  // (D, H, W)
    int batch_size = 1;
    std::shared_ptr<IndiceCache> cache;

    int64_t num_active() const { return features.size(0); }
    int64_t channels() const { return features.size(1); }
    GridShape grid() const { return {batch_size, spatial_shape[0], spatial_shape[1], spatial_shape[2]}; }
    // Same sites and cache, new features (spconv replace_feature): (M, C') rows must match.
    SparseTensor replace_feature(const Tensor& f) const;
};

// Build a tensor from voxel features and coordinates (copies nothing; starts a fresh map cache).
// Checks shapes, dtypes, that every coordinate is inside the grid and that none repeats:
// duplicates are an error (merge them first, e.g. by voxelising), naming the offending row.
SparseTensor sparse_tensor(const Tensor& features, const Tensor& indices, const Int3& spatial_shape,
                           int batch_size);

// SubMConv3d: output sites = input sites. weight (K, C_in, C_out), bias (C_out) or undefined.
SparseTensor subm_conv3d(const SparseTensor& x, const Tensor& weight, const Tensor& bias, const Int3& ksize,
                         const std::string& indice_key);
// SparseConv3d (stride, padding; e.g. k 3 s 2 p 1, k (3,1,1) s (2,1,1) p 0). Output sites sorted
// by (b, z, y, x); the map is stored under indice_key for a later inverse conv.
SparseTensor sparse_conv3d(const SparseTensor& x, const Tensor& weight, const Tensor& bias,
                           const ConvGeometry& geom, const std::string& indice_key);
// SparseInverseConv3d: restores the input sites of the strided conv stored under indice_key;
// y[i] += x[o] . W[k] for each pair (i -> o at offset k) of that conv. weight (K, C_in, C_out).
SparseTensor sparse_inverse_conv3d(const SparseTensor& x, const Tensor& weight, const Tensor& bias,
                                   const std::string& indice_key);

// BatchNorm1d + ReLU over the features (VoxelBackBone8x post_act_block; eps 1e-3, momentum 0.01).
SparseTensor sparse_batch_norm_relu(const SparseTensor& x, const Tensor& gamma, const Tensor& beta,
                                    Tensor& running_mean, Tensor& running_var, bool training,
                                    double momentum = 0.01, double eps = 1e-3);

// Dense (B, C, D, H, W) with zeros at inactive sites (spconv .dense()); differentiable.
Tensor sparse_to_dense(const SparseTensor& x);
// HeightCompression: (B, C*D, H, W), BEV channel = c*D + z (OpenPCDet height_compression.py).
Tensor height_compression(const SparseTensor& x);

}  // namespace lsf::sparse
