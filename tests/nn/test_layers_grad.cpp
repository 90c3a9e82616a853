// The layers wired to the primitives: a float64 central-difference check of d loss / d input and
// d loss / d every parameter through Conv2d -> BatchNorm2d (training) -> ReLU -> ConvTranspose2d ->
// ZeroPad2d -> Linear, so a wrong weight layout, a missing bias or a parameter that never gets
// its gradient fails here even when every primitive passes its own gradcheck.
#include <gtest/gtest.h>

#include <cmath>

#include "lib/ops/ops.h"
#include "nn/layers.h"

using namespace lsf;
using namespace lsf::nn;

namespace {
Tensor randn64(const Shape& s, Rng& rng) {
    Tensor t = Tensor::empty(s, DType::f64);
    for (int64_t i = 0; i < t.numel(); ++i) t.data<double>()[i] = rng.normal();
    return t;
}
}  // namespace

TEST(LayersGrad, CentralDifferencesThroughEveryLayer) {
    Rng rng(11);
    const DType f64 = DType::f64;
    Sequential net({std::make_shared<Conv2d>(2, 3, 3, 1, 1, true, rng, f64),
                    std::make_shared<BatchNorm2d>(3, 1e-3, 0.01, f64), std::make_shared<ReLU>(),
                    std::make_shared<ConvTranspose2d>(3, 2, 2, 2, 0, true, rng, f64), std::make_shared<ZeroPad2d>(1)});
    Linear head(10, 3, true, rng, f64);  // applied to the last axis: (B, 2, 10, 10) -> (B, 2, 10, 3)
    Tensor x = randn64({2, 2, 4, 4}, rng);
    Tensor probe = randn64({2, 2, 10, 3}, rng);
    x.set_requires_grad(true);
    auto loss_of = [&] { return sum(mul(head.forward(net.forward(x)), probe)); };
    backward(loss_of());

    std::vector<NamedTensor> params = net.named_parameters("net");
    for (const NamedTensor& p : head.named_parameters("head")) params.push_back(p);
    params.push_back({"input", x});
    ASSERT_EQ(params.size(), 2u + 2u + 2u + 2u + 1u);
    NoGradGuard ng;
    const double eps = 1e-6;
    for (const NamedTensor& p : params) {
        Tensor g = p.tensor.grad();
        ASSERT_TRUE(g.defined()) << p.name << " got no gradient";
        Tensor t = p.tensor;
        double* v = t.data<double>();
        // Every element of small tensors, a spread of 12 elements of larger ones.
        const int64_t n = p.tensor.numel(), stride = n <= 24 ? 1 : n / 12;
        for (int64_t i = 0; i < n; i += stride) {
            const double old = v[i];
            v[i] = old + eps;
            const double lp = loss_of().item();
            v[i] = old - eps;
            const double lm = loss_of().item();
            v[i] = old;
            const double num = (lp - lm) / (2 * eps);
            EXPECT_NEAR(g.data<double>()[i], num, 1e-5 * (1 + std::fabs(num))) << p.name << " element " << i;
        }
    }
}
