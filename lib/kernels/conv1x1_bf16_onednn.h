// The bf16 inference variant of conv2d_1x1_to_nhwc (conv2d_1x1_nhwc.h: AnchorHeadSingle's stacked
// cls / box / dir 1x1 convs into anchor order): y (B, HW, O) f32 = x_b^T W^T + b with x (B, C, HW)
// and W (O, C) rounded to bf16 (round to nearest even, bf16.h), products accumulated in f32 and the
// bias added in f32, as one oneDNN bf16 matmul per call (src read transposed from the NCHW buffer,
// no permute). Returns false when oneDNN has no JIT bf16 matmul for the shape (only its reference
// implementation). Tested against the f32
// kernel on bf16-rounded inputs (tests/core/test_bf16.cpp).
#pragma once
#include <cstdint>

namespace lsf::kernels {

bool conv2d_1x1_to_nhwc_bf16(const float* x, const float* w, const float* b, int64_t B, int64_t C, int64_t HW,
                             int64_t O, float* y);

}  // namespace lsf::kernels
