// sin of a tensor with its gradient, for OpenPCDet's add_sin_difference (the heading term of the
// box loss: sin(p)cos(t) - cos(p)sin(t) = sin(p - t)). A stand-in until lib/ops has sin/cos as
// listed primitives (ops.def); forward and backward side by side, float64-gradchecked in
// tests/detectors/test_anchor_head.cpp.
#pragma once
#include "lib/core/tensor.h"

namespace lsf::det {

Tensor sin_op(const Tensor& x);  // elementwise, f32 or f64; d/dx = cos(x)

}  // namespace lsf::det
