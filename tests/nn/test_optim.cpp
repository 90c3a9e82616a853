// Optimizer steps against hand-computed values (the expected numbers are written out below as
// plain double arithmetic from the torch.optim / OpenPCDet formulas, not produced by the code
// under test): SGD (+momentum, weight decay, nesterov), Adam (L2), AdamW, OpenPCDet's
// adam_onecycle (true weight decay + OneCycle lr/beta1), the OneCycle schedule at chosen steps,
// gradient-norm clipping and its thread-count independence, frozen parameters, state round trip.
#include <gtest/gtest.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <cmath>

#include "lib/core/rng.h"
#include "nn/optim/build.h"
#include "nn/optim/onecycle.h"
#include "nn/optim/optimizer.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::nn;

namespace {
// A model with two parameters whose values and gradients the test sets directly.
struct Params : Module {
    Tensor a, b;
    Params(std::vector<float> va, std::vector<float> vb) : Module("Params") {
        a = register_parameter("a", Tensor::from_vector<float>(va, {int64_t(va.size())}));
        b = register_parameter("b", Tensor::from_vector<float>(vb, {int64_t(vb.size())}));
    }
};
void set_grads(ParamStore& s, const std::vector<float>& ga, const std::vector<float>& gb) {
    for (size_t i = 0; i < ga.size(); ++i) s.grad()[s.slots()[0].offset + int64_t(i)] = ga[i];
    for (size_t i = 0; i < gb.size(); ++i) s.grad()[s.slots()[1].offset + int64_t(i)] = gb[i];
}
float at(const Tensor& t, int64_t i) { return t.data<float>()[i]; }
}  // namespace

TEST(Optim, SgdMomentumWeightDecay) {
    Params m({1.0f, -2.0f}, {0.0f});
    ParamStore store(m);
    SGD opt(store, 0.1, 0.9, 0.01);
    set_grads(store, {0.5f, 0.25f}, {0.0f});
    opt.step();
    // d = g + wd p = (0.51, 0.23); buf = d; p -= lr buf.
    EXPECT_NEAR(at(m.a, 0), 1.0 - 0.1 * 0.51, 1e-7);
    EXPECT_NEAR(at(m.a, 1), -2.0 - 0.1 * 0.23, 1e-7);
    opt.step();  // same gradient again
    const double d0 = 0.5 + 0.01 * 0.949, d1 = 0.25 + 0.01 * -2.023;
    EXPECT_NEAR(at(m.a, 0), 0.949 - 0.1 * (0.9 * 0.51 + d0), 1e-6);   // 0.852151
    EXPECT_NEAR(at(m.a, 1), -2.023 - 0.1 * (0.9 * 0.23 + d1), 1e-6);  // -2.066677
    EXPECT_EQ(opt.steps_taken(), 2);

    Params n({1.0f}, {0.0f});
    ParamStore s2(n);
    SGD nes(s2, 0.1, 0.9, 0.01, true);
    set_grads(s2, {0.5f}, {0.0f});
    nes.step();  // nesterov: p -= lr (d + momentum buf) with buf = d on the first step
    EXPECT_NEAR(at(n.a, 0), 1.0 - 0.1 * 1.9 * 0.51, 1e-7);
}

TEST(Optim, AdamTwoStepsHandComputed) {
    Params m({1.0f}, {2.0f});
    ParamStore store(m);
    Adam opt(store, 0.01, 0.9, 0.999, 1e-8, 0.1);  // torch.optim.Adam with L2 weight decay 0.1
    set_grads(store, {0.5f}, {0.0f});
    opt.step();
    double p = 1.0, g = 0.5 + 0.1 * p;
    double mm = 0.1 * g, v = 0.001 * g * g;
    p -= 0.01 / (1 - 0.9) * mm / (std::sqrt(v) / std::sqrt(1 - 0.999) + 1e-8);
    EXPECT_NEAR(at(m.a, 0), p, 1e-7);
    // b: gradient 0 but L2 makes it 0.2: the same first-step magnitude, lr.
    EXPECT_NEAR(at(m.b, 0), 2.0 - 0.01, 1e-6);
    set_grads(store, {-0.25f}, {0.0f});
    opt.step();
    g = -0.25 + 0.1 * p;
    mm = 0.9 * mm + 0.1 * g;
    v = 0.999 * v + 0.001 * g * g;
    p -= 0.01 / (1 - 0.81) * mm / (std::sqrt(v) / std::sqrt(1 - 0.999 * 0.999) + 1e-8);
    EXPECT_NEAR(at(m.a, 0), p, 1e-6);
}

TEST(Optim, AdamWDecouplesWeightDecay) {
    Params m({3.0f}, {0.0f});
    ParamStore store(m);
    AdamW opt(store, 0.1, 0.9, 0.999, 1e-8, 0.5);
    set_grads(store, {2.0f}, {0.0f});
    opt.step();
    // p *= 1 - lr wd = 0.95 -> 2.85; then the first Adam step moves by lr * g/|g| (eps aside).
    EXPECT_NEAR(at(m.a, 0), 3.0 * (1 - 0.1 * 0.5) - 0.1 * (1.0 / (1.0 + 1e-8 / 2.0)), 1e-6);
    EXPECT_NEAR(at(m.b, 0), 0.0, 1e-12);  // decay of 0 is 0; zero grad moves nothing
}

TEST(Optim, OneCycleAtChosenSteps) {
    OneCycle oc(10, 0.01);  // PCT_START 0.4 -> boundary int(4.0) = 4; DIV_FACTOR 10; MOMS (0.95, 0.85)
    EXPECT_EQ(oc.phase_boundary(), 4);
    const double r2 = std::sqrt(2.0) / 2, r3 = std::sqrt(3.0) / 2;
    EXPECT_NEAR(oc.lr(0), 0.001, 1e-15);
    EXPECT_NEAR(oc.momentum(0), 0.95, 1e-15);
    EXPECT_NEAR(oc.lr(1), 0.01 + (0.001 - 0.01) / 2 * (1 + r2), 1e-15);  // pct 0.25
    EXPECT_NEAR(oc.momentum(1), 0.85 + 0.05 * (1 + r2), 1e-15);
    EXPECT_NEAR(oc.lr(2), 0.0055, 1e-15);  // pct 0.5: the midpoint
    EXPECT_NEAR(oc.momentum(2), 0.90, 1e-15);
    EXPECT_NEAR(oc.lr(4), 0.01, 1e-15);  // phase 2 starts at the peak
    EXPECT_NEAR(oc.momentum(4), 0.85, 1e-15);
    EXPECT_NEAR(oc.lr(7), 1e-7 + (0.01 - 1e-7) / 2, 1e-15);  // pct 3/6; final lr = LR / 10 / 1e4
    EXPECT_NEAR(oc.momentum(7), 0.90, 1e-15);
    EXPECT_NEAR(oc.lr(9), 1e-7 + (0.01 - 1e-7) / 2 * (1 - r3), 1e-15);  // pct 5/6
    EXPECT_NEAR(oc.momentum(9), 0.95 + (0.85 - 0.95) / 2 * (1 - r3), 1e-15);
    EXPECT_EQ(OneCycle(7, 0.01).phase_boundary(), 2);  // int(2.8)
    try {  // int(0.8) = 0: empty first phase; the message says what to change
        OneCycle(2, 0.01);
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("2 iterations in total"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("train more iterations"), std::string::npos) << e.what();
    }
}

TEST(Optim, AdamOneCycleMatchesOpenPCDet) {
    OptimizationConfig cfg;  // OpenPCDet defaults: adam_onecycle, wd 0.01, MOMS (0.95, 0.85), DIV 10, PCT 0.4
    cfg.lr = 0.01;
    cfg.num_epochs = 1;
    Params m({1.0f}, {0.0f});
    ParamStore store(m);
    auto opt = build_optimizer(store, cfg);
    auto sched = build_scheduler(cfg, 10);  // 10 iterations in all
    // Iteration 0: lr 0.001, beta1 0.95.
    sched->step(0, *opt);
    set_grads(store, {0.5f}, {0.0f});
    opt->step();
    double p = 1.0 * (1 - 0.001 * 0.01);  // OptimWrapper true_wd: p *= 1 - wd lr, then Adam(wd = 0)
    double mm = 0.05 * 0.5, v = 0.01 * 0.25;
    p -= 0.001 / (1 - 0.95) * mm / (std::sqrt(v) / std::sqrt(1 - 0.99) + 1e-8);
    EXPECT_NEAR(at(m.a, 0), p, 1e-7);  // 0.99899
    // Iteration 1: lr and beta1 at pct 0.25; the bias correction uses the new beta1.
    sched->step(1, *opt);
    const double r2 = std::sqrt(2.0) / 2;
    const double lr1 = 0.01 - 0.0045 * (1 + r2), b1 = 0.85 + 0.05 * (1 + r2);
    EXPECT_NEAR(opt->lr(), lr1, 1e-15);
    EXPECT_NEAR(opt->momentum(), b1, 1e-15);
    set_grads(store, {-0.25f}, {0.0f});
    opt->step();
    p *= 1 - lr1 * 0.01;
    mm = b1 * mm + (1 - b1) * -0.25;
    v = 0.99 * v + 0.01 * 0.0625;
    p -= lr1 / (1 - b1 * b1) * mm / (std::sqrt(v) / std::sqrt(1 - 0.99 * 0.99) + 1e-8);
    EXPECT_NEAR(at(m.a, 0), p, 1e-6);
}

TEST(Optim, FrozenParametersAreSkipped) {
    Params m({1.0f}, {1.0f});
    ParamStore store(m);
    AdamW opt(store, 0.1, 0.9, 0.999, 1e-8, 0.5);
    m.b.impl().requires_grad = false;  // like OpenPCDet's `if p.requires_grad is False: continue`
    set_grads(store, {1.0f}, {1.0f});
    opt.step();
    EXPECT_NE(at(m.a, 0), 1.0f);
    EXPECT_EQ(at(m.b, 0), 1.0f);  // no update and no decay
}

TEST(Optim, GradClipHandComputed) {
    Params m({0.0f, 0.0f}, {0.0f});
    ParamStore store(m);
    set_grads(store, {3.0f, 4.0f}, {12.0f});
    EXPECT_NEAR(clip_grad_norm(store, 20.0), 13.0, 1e-12);  // sqrt(9 + 16 + 144); no clipping
    EXPECT_EQ(store.grad()[store.slots()[1].offset], 12.0f);
    EXPECT_NEAR(clip_grad_norm(store, 10.0), 13.0, 1e-12);
    const double c = 10.0 / (13.0 + 1e-6);  // torch: max_norm / (total + 1e-6)
    EXPECT_NEAR(store.grad()[0], 3.0 * c, 1e-6);
    EXPECT_NEAR(store.grad()[1], 4.0 * c, 1e-6);
    EXPECT_NEAR(store.grad()[store.slots()[1].offset], 12.0 * c, 1e-6);
    EXPECT_NEAR(grad_norm(store), 10.0, 1e-5);  // GRAD_NORM_CLIP 10
    EXPECT_THROW(clip_grad_norm(store, 0.0), Error);
}

TEST(Optim, GradNormIndependentOfThreadCount) {
    Rng rng(5);
    std::vector<float> big(300001);
    for (float& x : big) x = float(rng.normal());
    Params m(big, {1.0f});
    ParamStore store(m);
    set_grads(store, big, {0.5f});
#ifdef _OPENMP
    const int saved = omp_get_max_threads();
    omp_set_num_threads(1);
    const double n1 = grad_norm(store);
    omp_set_num_threads(2);
    const double n2 = grad_norm(store);
    omp_set_num_threads(3);
    const double n3 = grad_norm(store);
    omp_set_num_threads(saved);
    EXPECT_EQ(n1, n2);  // bitwise: fixed blocks summed in order
    EXPECT_EQ(n1, n3);
#endif
    double ref = 0.25;  // plain double loop
    for (float x : big) ref += double(x) * x;
    EXPECT_NEAR(grad_norm(store), std::sqrt(ref), 1e-9 * std::sqrt(ref));
}

TEST(Optim, StateRoundTripAndMismatch) {
    Params m({1.0f, 2.0f}, {3.0f});
    ParamStore store(m);
    Adam opt(store, 0.01);
    set_grads(store, {0.1f, 0.2f}, {0.3f});
    opt.step();
    opt.step();
    std::vector<NamedTensor> st = opt.state();
    ASSERT_EQ(st.size(), 5u);  // step, exp_avg/{a,b}, exp_avg_sq/{a,b}
    EXPECT_EQ(st[0].name, "step");
    EXPECT_EQ(st[1].name, "exp_avg/a");
    EXPECT_EQ(st[4].name, "exp_avg_sq/b");
    std::vector<NamedTensor> copy;
    for (const NamedTensor& t : st) copy.push_back({t.name, t.tensor.clone()});
    Params m2({1.0f, 2.0f}, {3.0f});
    ParamStore store2(m2);
    Adam opt2(store2, 0.01);
    opt2.load_state(copy, "test");
    EXPECT_EQ(opt2.steps_taken(), 2);
    EXPECT_EQ(opt2.state()[3].tensor.to_vector<float>(), st[3].tensor.to_vector<float>());
    copy.pop_back();
    std::string msg = lsf::test::error_of([&] { opt2.load_state(copy, "test"); });
    EXPECT_NE(msg.find("test: optimizer state does not match the optimizer: missing 'exp_avg_sq/b'"),
              std::string::npos)
        << msg;
    copy.push_back({"exp_avg_sq/b", Tensor::zeros({2}, DType::f32)});  // b is one value, not two
    msg = lsf::test::error_of([&] { opt2.load_state(copy, "test"); });
    EXPECT_NE(msg.find("'exp_avg_sq/b' is f32(2) in the file, f32(1) in the optimizer"), std::string::npos) << msg;
    SGD sgd(store2, 0.1, 0.9);
    EXPECT_THROW(sgd.load_state(st, "test"), Error);  // Adam state into SGD: unexpected names
}

TEST(Optim, BuildFromOpenPCDetConfig) {
    Params m({1.0f}, {0.0f});
    ParamStore store(m);
    OptimizationConfig cfg;
    cfg.optimizer = "adam";
    cfg.lr = 0.01;
    cfg.num_epochs = 6;
    cfg.decay_step_list = {2, 4};  // epochs
    cfg.lr_decay = 0.1;
    cfg.lr_clip = 0.0005;
    auto adam = build_optimizer(store, cfg);
    ASSERT_NE(dynamic_cast<Adam*>(adam.get()), nullptr);
    EXPECT_FALSE(static_cast<Adam*>(adam.get())->decoupled);  // OpenPCDet 'adam': L2 in the gradient
    EXPECT_DOUBLE_EQ(static_cast<Adam*>(adam.get())->weight_decay, 0.01);
    // LambdaLR step decay, called with the iteration: boundaries at 2 * 10 and 4 * 10 iterations.
    auto sched = build_scheduler(cfg, 10);
    sched->step(19, *adam);
    EXPECT_NEAR(adam->lr(), 0.01, 1e-15);
    sched->step(20, *adam);
    EXPECT_NEAR(adam->lr(), 0.001, 1e-15);
    sched->step(40, *adam);
    EXPECT_NEAR(adam->lr(), 0.0005, 1e-15);  // 0.0001 clipped at LR_CLIP
    cfg.optimizer = "sgd";
    auto sgd = build_optimizer(store, cfg);
    EXPECT_DOUBLE_EQ(sgd->momentum(), 0.9);
    cfg.optimizer = "adam_onecycle";
    auto oc = build_optimizer(store, cfg);
    ASSERT_NE(dynamic_cast<Adam*>(oc.get()), nullptr);
    EXPECT_TRUE(static_cast<Adam*>(oc.get())->decoupled);
    EXPECT_DOUBLE_EQ(static_cast<Adam*>(oc.get())->beta2, 0.99);
    cfg.optimizer = "adagrad";
    EXPECT_THROW(build_optimizer(store, cfg), Error);
    cfg.optimizer = "sgd";
    cfg.lr_warmup = true;
    EXPECT_THROW(build_scheduler(cfg, 10), Error);
}
