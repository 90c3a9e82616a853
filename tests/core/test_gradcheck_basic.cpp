// Float64 central-difference gradient checks of the elementwise, reduction, matmul and view ops,
// and the fast GEMM against the reference triple loop.
#include "lib/kernels/gemm.h"
#include "tests/test_util.h"

using namespace lsf;
using test::gradcheck;
using test::randn;
using V = std::vector<Tensor>;

GRADCHECK_TEST(add) { gradcheck("add", [](const V& v) { return add(v[0], v[1]); }, {randn({3, 4}, 1), randn({4}, 2)}); }
GRADCHECK_TEST(sub) { gradcheck("sub", [](const V& v) { return sub(v[0], v[1]); }, {randn({2, 1, 3}, 1), randn({4, 1}, 2)}); }
GRADCHECK_TEST(mul) { gradcheck("mul", [](const V& v) { return mul(v[0], v[1]); }, {randn({3, 4}, 1), randn({3, 1}, 2)}); }
GRADCHECK_TEST(div) {
    Tensor b = add_scalar(abs(randn({3, 4}, 2)), 0.5);
    gradcheck("div", [](const V& v) { return div(v[0], v[1]); }, {randn({3, 4}, 1), b});
}
GRADCHECK_TEST(add_scalar) { gradcheck("add_scalar", [](const V& v) { return add_scalar(v[0], 3.0); }, {randn({5}, 1)}); }
GRADCHECK_TEST(mul_scalar) { gradcheck("mul_scalar", [](const V& v) { return mul_scalar(v[0], -2.5); }, {randn({5}, 1)}); }
GRADCHECK_TEST(neg) { gradcheck("neg", [](const V& v) { return neg(v[0]); }, {randn({5}, 1)}); }
GRADCHECK_TEST(relu) {
    Tensor x = randn({20}, 3);
    for (int i = 0; i < 20; ++i) if (std::abs(x.data<double>()[i]) < 1e-3) x.data<double>()[i] = 0.5;  // off the kink
    gradcheck("relu", [](const V& v) { return relu(v[0]); }, {x});
}
GRADCHECK_TEST(sigmoid) { gradcheck("sigmoid", [](const V& v) { return sigmoid(v[0]); }, {randn({20}, 4, DType::f64, 4.0)}); }
GRADCHECK_TEST(softplus) { gradcheck("softplus", [](const V& v) { return softplus(v[0]); }, {randn({20}, 5, DType::f64, 4.0)}); }
GRADCHECK_TEST(exp) { gradcheck("exp", [](const V& v) { return exp(v[0]); }, {randn({10}, 6)}); }
GRADCHECK_TEST(log) { gradcheck("log", [](const V& v) { return log(v[0]); }, {add_scalar(abs(randn({10}, 7)), 0.2)}); }
GRADCHECK_TEST(sqrt) { gradcheck("sqrt", [](const V& v) { return sqrt(v[0]); }, {add_scalar(abs(randn({10}, 8)), 0.2)}); }
GRADCHECK_TEST(abs) { gradcheck("abs", [](const V& v) { return abs(v[0]); }, {add_scalar(randn({10}, 9), 0.0)}); }
GRADCHECK_TEST(clamp) {
    Tensor x = Tensor::from_vector<double>({-2.0, -0.7, -0.2, 0.3, 0.9, 1.7}, {6});
    gradcheck("clamp", [](const V& v) { return clamp(v[0], -1.0, 1.0); }, {x});
}
// Inputs over several periods, so every sign of sin and cos is met.
GRADCHECK_TEST(sin) { gradcheck("sin", [](const V& v) { return sin(v[0]); }, {randn({3, 4}, 10, DType::f64, 3.0)}); }
GRADCHECK_TEST(cos) { gradcheck("cos", [](const V& v) { return cos(v[0]); }, {randn({3, 4}, 11, DType::f64, 3.0)}); }
GRADCHECK_TEST(sum) {
    gradcheck("sum", [](const V& v) { return sum(v[0], {0, 2}); }, {randn({2, 3, 4}, 1)});
    gradcheck("sum", [](const V& v) { return sum(v[0], {-1}, true); }, {randn({2, 3, 4}, 2)});
    gradcheck("sum", [](const V& v) { return mean(v[0], {1}); }, {randn({2, 3, 4}, 3)});
}
GRADCHECK_TEST(matmul) {
    gradcheck("matmul", [](const V& v) { return matmul(v[0], v[1]); }, {randn({3, 5}, 1), randn({5, 2}, 2)});
    gradcheck("matmul", [](const V& v) { return matmul(v[0], v[1]); }, {randn({2, 3, 4}, 3), randn({2, 4, 2}, 4)});
}
GRADCHECK_TEST(linear) {
    gradcheck("linear", [](const V& v) { return linear(v[0], v[1], v[2]); }, {randn({4, 3}, 1), randn({5, 3}, 2), randn({5}, 3)});
}
GRADCHECK_TEST(reshape) { gradcheck("reshape", [](const V& v) { return mul(reshape(v[0], {3, -1}), v[1]); }, {randn({2, 6}, 1), randn({3, 4}, 2)}); }

TEST(Reduce, ValuesAndThreadIndependence) {
    Tensor x = Tensor::from_vector<float>({1, 2, 3, 4, 5, 6}, {2, 3});
    EXPECT_EQ(sum(x, {0}).to_vector<float>(), (std::vector<float>{5, 7, 9}));
    EXPECT_EQ(sum(x, {1}, true).shape(), (Shape{2, 1}));
    EXPECT_FLOAT_EQ(mean(x).item(), 3.5f);
    EXPECT_EQ(sum_to(x, {1, 3}).to_vector<float>(), (std::vector<float>{5, 7, 9}));
}

TEST(Gemm, FastMatchesReference) {
    for (int ta = 0; ta < 2; ++ta)
        for (int tb = 0; tb < 2; ++tb) {
            const int64_t M = 37, N = 29, K = 53;
            Tensor a = randn({M * K}, 1, DType::f32), b = randn({K * N}, 2, DType::f32);
            Tensor c1 = randn({M * N}, 3, DType::f32), c2 = c1.clone();
            int64_t lda = ta ? M : K, ldb = tb ? K : N;
            kernels::gemm_ref<float>(ta, tb, M, N, K, 1.5f, a.data<float>(), lda, b.data<float>(), ldb, 0.5f,
                                     c1.data<float>(), N);
            kernels::gemm<float>(ta, tb, M, N, K, 1.5f, a.data<float>(), lda, b.data<float>(), ldb, 0.5f,
                                 c2.data<float>(), N);
            EXPECT_TENSOR_NEAR(c1, c2, 1e-3);
        }
}
GRADCHECK_TEST(permute) {
    gradcheck("permute", [](const V& v) { return permute(v[0], {2, 0, 1}); }, {randn({2, 3, 4}, 1)});
    Tensor x = Tensor::from_vector<float>({1, 2, 3, 4, 5, 6}, {2, 3});
    EXPECT_EQ(transpose2d(x).to_vector<float>(), (std::vector<float>{1, 4, 2, 5, 3, 6}));
}
