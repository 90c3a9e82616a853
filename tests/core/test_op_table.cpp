// The op table as code (lib/ops/op_table.h, generated from lib/ops/ops.def): names and check kinds
// per Op, the Op a recorded node carries, and backward profiles keyed by Op. Whether every listed op
// has its check in some test binary is tests/op_table/test_op_table.cpp.
#include <set>
#include <string>

#include "tests/test_util.h"

using namespace lsf;

TEST(OpTable, NamesAreUniqueAndFindTheirOp) {
    std::set<std::string> names;
    for (int i = 0; i < kNumOps; ++i) {
        const Op op = Op(i);
        EXPECT_TRUE(names.insert(op_name(op)).second) << op_name(op) << " is listed twice";
        Op found;
        ASSERT_TRUE(op_by_name(op_name(op), &found)) << op_name(op);
        EXPECT_EQ(found, op);
    }
    Op none;
    EXPECT_FALSE(op_by_name("sin_op", &none));
    EXPECT_STREQ(op_name(Op::conv_bn_relu_chain), "conv_bn_relu_chain");
    EXPECT_EQ(op_check(Op::conv_bn_relu_chain), OpCheck::equivalence);
    EXPECT_EQ(op_check(Op::subm_conv3d), OpCheck::gradcheck);
}

TEST(OpTable, NodesCarryTheirOpAndProfilesCountByOp) {
    Tensor x = test::randn({3}, 1).set_requires_grad();
    Tensor y = sum(sin(mul(x, x)));
    EXPECT_EQ(y.impl().grad_fn->op, Op::sum);
    EXPECT_EQ(test::ops_in_graph(y), (std::set<Op>{Op::sum, Op::sin, Op::mul}));
    BackwardProfile prof;
    backward(y);
    EXPECT_EQ(prof.of(Op::sin).calls, 1);
    EXPECT_EQ(prof.of(Op::mul).calls, 1);
    EXPECT_EQ(prof.of(Op::cos).calls, 0);
    EXPECT_EQ(prof.of(Op::sin).name, "sin");
}

// A backward that returns a gradient of the wrong shape fails with the op's name from the table.
TEST(OpTable, BadBackwardNamesItsOp) {
    Tensor x = test::randn({3}, 2).set_requires_grad();
    Tensor y = x.detach().clone();
    record(y, Op::gather, {x}, [](const Tensor&) -> Grads { return {Tensor::zeros({4}, DType::f64)}; });
    const std::string e = test::error_of([&] { backward(sum(y)); });
    EXPECT_NE(e.find("op gather: gradient 0"), std::string::npos) << e;
}
