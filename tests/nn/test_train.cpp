// End-to-end: a tiny MLP (Linear + BatchNorm1d + ReLU) fitted to a smooth 2-D function with
// OpenPCDet's adam_onecycle and gradient clipping; the loss must fall by 20x and end below a fixed
// bound, and two runs with one seed must agree bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "lib/ops/ops.h"
#include "nn/layers.h"
#include "nn/optim/build.h"
#include "nn/param_store.h"

using namespace lsf;
using namespace lsf::nn;

namespace {
struct TrainRun {
    double first_loss, final_loss;
    std::vector<float> weights;
};

TrainRun train_mlp(uint64_t seed, int steps) {
    Rng rng(seed);
    Sequential mlp({std::make_shared<Linear>(2, 32, false, rng), std::make_shared<BatchNorm1d>(32),
                    std::make_shared<ReLU>(), std::make_shared<Linear>(32, 32, true, rng), std::make_shared<ReLU>(),
                    std::make_shared<Linear>(32, 1, true, rng)});
    const int64_t n = 256;
    std::vector<float> xs, ys;
    for (int64_t i = 0; i < n; ++i) {
        double a = rng.uniform(-2, 2), b = rng.uniform(-2, 2);
        xs.push_back(float(a));
        xs.push_back(float(b));
        ys.push_back(float(std::sin(a) * std::cos(b)));
    }
    Tensor x = Tensor::from_vector<float>(xs, {n, 2}), y = Tensor::from_vector<float>(ys, {n, 1});
    ParamStore store(mlp);
    OptimizationConfig cfg;
    cfg.lr = 0.01;
    cfg.num_epochs = 1;
    auto opt = build_optimizer(store, cfg);
    auto sched = build_scheduler(cfg, steps);
    TrainRun r{0, 0, {}};
    for (int it = 0; it < steps; ++it) {
        sched->step(it, *opt);
        store.zero_grad();
        Tensor d = sub(mlp.forward(x), y);
        Tensor loss = mean(mul(d, d));
        if (it == 0) r.first_loss = loss.item();
        backward(loss);
        clip_grad_norm(store, cfg.grad_norm_clip);
        opt->step();
    }
    mlp.eval();
    Tensor d = sub(mlp.forward(x), y);
    r.final_loss = mean(mul(d, d)).item();
    r.weights = std::vector<float>(store.data(), store.data() + store.arena_size());
    return r;
}
}  // namespace

TEST(Train, TinyMlpLossFalls) {
    // One thread: with 2 cores shared by several jobs, OpenMP regions around tiny GEMMs spend most
    // of their time waiting for a descheduled thread (measured 12.7 s vs 0.3 s for this test).
#ifdef _OPENMP
    const int saved = omp_get_max_threads();
    omp_set_num_threads(1);
#endif
    TrainRun r = train_mlp(42, 400);
    std::printf("tiny MLP: loss %.5f -> %.5f after 400 adam_onecycle steps\n", r.first_loss, r.final_loss);
    EXPECT_GT(r.first_loss, 0.1);  // the target's variance is about 0.2
    EXPECT_LT(r.final_loss, 0.01) << "first " << r.first_loss;
    EXPECT_LT(r.final_loss, r.first_loss / 20);
    TrainRun again = train_mlp(42, 400);
    EXPECT_EQ(again.weights, r.weights);  // deterministic
#ifdef _OPENMP
    omp_set_num_threads(saved);
#endif
}
