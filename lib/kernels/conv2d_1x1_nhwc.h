// 1x1 convolution from an NCHW input to a channels-last (NHWC) output: y (B, HW, O) = (W x_b + b)^T
// per sample, x (B, C, HW), W (O, C). It is AnchorHeadSingle's stacked cls / box / dir convs at
// inference (anchor order is channels-last). GEMMs (gemm.h) over tiles of 512 pixels run one per
// thread, so each (O, 512) result stays in L2 while it is transposed out; no pass over a full-size
// NCHW result and no permute. Tested in tests/detectors/test_fused_head.cpp against conv2d + permute.
#pragma once
#include <cstdint>

namespace lsf::kernels {

template <class T>
void conv2d_1x1_to_nhwc(const T* x, const T* w, const T* b, int64_t B, int64_t C, int64_t HW, int64_t O, T* y);

}  // namespace lsf::kernels
