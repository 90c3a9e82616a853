// Angle helpers of the box losses, built on the listed ops lsf::sin / lsf::cos (lib/ops, each
// float64-gradchecked). sin_difference is OpenPCDet's add_sin_difference (the heading term of the
// box regression loss, second's "sin error" encoding): sin(a)cos(b) - cos(a)sin(b) = sin(a - b).
#pragma once
#include "lib/core/tensor.h"

namespace lsf::det {

// sin(a - b) elementwise, a and b of one shape, f32 or f64, with gradients to both.
Tensor sin_difference(const Tensor& a, const Tensor& b);

}  // namespace lsf::det
