// Comparing two named-tensor states by name, shape and dtype: what loading a checkpoint checks
// before it touches a model (nn/checkpoint.cpp) or an optimizer (nn/optim/optimizer.cpp), in the
// spirit of torch.nn.Module.load_state_dict(strict=True)'s missing / unexpected / size-mismatch report.
#pragma once
#include <string>
#include <vector>

#include "nn/module.h"

namespace lsf::nn {

// Problems between `given` (a file's state) and `expected` (what the model or optimizer holds):
// "missing 'x'", "'x' is f32(6, 3) in the file, f32(8, 3) in the <owner>", "unexpected 'y'".
// Empty = identical layout. Order: expected's order, then the unexpected names in given's order.
std::vector<std::string> state_mismatches(const std::vector<NamedTensor>& given,
                                          const std::vector<NamedTensor>& expected, const std::string& owner);

// The first 8 problems joined with "; ", plus the total when there are more (for one error line).
std::string join_problems(const std::vector<std::string>& problems);

}  // namespace lsf::nn
