// VoxelBackBone8x's downsampling written down once: the strided convs' geometry, the total stride
// and the output sparse shape (spconv's output-size rule per conv). Kept apart from the module so
// that config validation (detectors/config, and its fuzz target) needs only this, not the engine.
#include "detectors/backbones_3d/spconv_backbone.h"

namespace lsf::det {

const sparse::ConvGeometry VoxelBackBone8x::kDown{{3, 3, 3}, {2, 2, 2}, {1, 1, 1}};
const sparse::ConvGeometry VoxelBackBone8x::kDown4{{3, 3, 3}, {2, 2, 2}, {0, 1, 1}};
const sparse::ConvGeometry VoxelBackBone8x::kOut{{3, 1, 1}, {2, 1, 1}, {0, 0, 0}};

namespace {
// The strided convs in forward order: conv2, conv3, conv4, conv_out.
const sparse::ConvGeometry* const kStridedChain[] = {&VoxelBackBone8x::kDown, &VoxelBackBone8x::kDown,
                                                     &VoxelBackBone8x::kDown4, &VoxelBackBone8x::kOut};
}  // namespace

sparse::Int3 VoxelBackBone8x::stride() {
    sparse::Int3 s{1, 1, 1};
    for (const sparse::ConvGeometry* g : kStridedChain)
        for (int a = 0; a < 3; ++a) s[size_t(a)] *= g->stride[size_t(a)];
    return s;
}

sparse::Int3 VoxelBackBone8x::output_shape(const sparse::Int3& in) {
    sparse::GridShape s{1, in[0], in[1], in[2]};
    for (const sparse::ConvGeometry* g : kStridedChain) s = sparse::conv_output_shape(s, *g);
    return {s.d, s.h, s.w};
}

}  // namespace lsf::det
