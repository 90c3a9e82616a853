// sin_difference: see angle_ops.h. One sin of the difference instead of the four products of
// OpenPCDet's add_sin_difference: the same value, one rounding fewer.
#include "detectors/model_utils/angle_ops.h"

#include "lib/ops/ops.h"

namespace lsf::det {

Tensor sin_difference(const Tensor& a, const Tensor& b) { return sin(sub(a, b)); }

}  // namespace lsf::det
