// The op table test (docs/DEVELOPING.md, ggml's op-count check): every op listed in lib/ops/ops.def
// must have a float64 gradient check registered with GRADCHECK_TEST, and every registered check
// must name a listed op.
#include <set>
#include <string>

#include "tests/test_util.h"

namespace {
const std::set<std::string>& listed_ops() {
    static const std::set<std::string> ops = {
#define LSF_OP(name) #name,
#include "lib/ops/ops.def"
#undef LSF_OP
    };
    return ops;
}
}  // namespace

TEST(OpTable, EveryListedOpHasAGradcheck) {
    const auto& checked = lsf::test::gradchecked_ops();
    EXPECT_GE(listed_ops().size(), 36u);
    for (const std::string& op : listed_ops()) EXPECT_TRUE(checked.count(op)) << "op '" << op << "' has no GRADCHECK_TEST";
}

TEST(OpTable, EveryGradcheckNamesAListedOp) {
    for (const std::string& op : lsf::test::gradchecked_ops())
        EXPECT_TRUE(listed_ops().count(op)) << "GRADCHECK_TEST(" << op << ") is not in lib/ops/ops.def";
}
