// Tensor basics and the autograd mechanics: recording only when needed, accumulation, no-grad,
// detach, shape checks, the caching allocator.
#include "lib/core/allocator.h"
#include "tests/test_util.h"

using namespace lsf;

TEST(Tensor, CreationShapesAndAlignment) {
    Tensor t = Tensor::zeros({2, 3, 4});
    EXPECT_EQ(t.numel(), 24);
    EXPECT_EQ(t.size(-1), 4);
    EXPECT_EQ(t.str(), "f32(2, 3, 4)");
    EXPECT_EQ(reinterpret_cast<uintptr_t>(t.raw()) % 64, 0u);
    EXPECT_EQ(t.data<float>()[23], 0.0f);
    EXPECT_THROW(t.data<double>(), Error);
    EXPECT_THROW(t.size(3), Error);
    Tensor i = Tensor::from_vector<int64_t>({1, 2, 3}, {3});
    EXPECT_EQ(i.dtype(), DType::i64);
    EXPECT_EQ(i.to(DType::f32).data<float>()[2], 3.0f);
    EXPECT_THROW(Tensor::from_vector<float>({1, 2}, {3}), Error);
    EXPECT_THROW(check_shape(t, {2, -1, 5}, "x"), Error);
    EXPECT_NO_THROW(check_shape(t, {2, -1, 4}, "x"));
}

TEST(Autograd, RecordsOnlyWhenNeeded) {
    Tensor a = Tensor::full({3}, 2.0, DType::f64);
    Tensor b = Tensor::full({3}, 5.0, DType::f64);
    Tensor c = mul(a, b);
    EXPECT_TRUE(c.is_leaf());  // no input requires grad: nothing recorded
    a.set_requires_grad();
    Tensor d = mul(a, b);
    EXPECT_FALSE(d.is_leaf());
    {
        NoGradGuard ng;
        Tensor e = mul(a, b);
        EXPECT_TRUE(e.is_leaf());
        EXPECT_FALSE(e.requires_grad());
    }
    EXPECT_TRUE(mul(a.detach(), b).is_leaf());
}

TEST(Autograd, AccumulatesAndReusesInputs) {
    Tensor x = Tensor::full({2}, 3.0, DType::f64).set_requires_grad();
    // y = x*x + x  -> dy/dx = 2x + 1 = 7 per element, summed over two uses of x
    Tensor y = sum(add(mul(x, x), x));
    backward(y);
    EXPECT_DOUBLE_EQ(x.grad().data<double>()[0], 7.0);
    // a second backward accumulates (+=)
    backward(sum(x));
    EXPECT_DOUBLE_EQ(x.grad().data<double>()[1], 8.0);
    x.zero_grad();
    EXPECT_FALSE(x.grad().defined());
    EXPECT_THROW(backward(add(x, x)), Error);  // not a scalar
}

TEST(Autograd, BroadcastGradientsSumBack) {
    Tensor a = test::randn({4, 3}, 1).set_requires_grad();
    Tensor b = test::randn({3}, 2).set_requires_grad();
    backward(sum(add(a, b)));
    for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(b.grad().data<double>()[i], 4.0);
    for (int i = 0; i < 12; ++i) EXPECT_DOUBLE_EQ(a.grad().data<double>()[i], 1.0);
}

TEST(Allocator, ReusesFreedBlocks) {
    void* first;
    {
        Tensor t = Tensor::empty({1 << 20});
        first = t.raw();
    }
    Tensor u = Tensor::empty({1 << 20});
    EXPECT_EQ(u.raw(), first);
    EXPECT_GE(allocator_stats().peak_in_use, size_t(4) << 20);
}
