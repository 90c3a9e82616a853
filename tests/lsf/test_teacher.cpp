// Tests of the LSF teacher (detectors/lsf/teacher.h): the EMA update equals a hand-computed
// blend of the parameters and leaves BatchNorm buffers alone; a frozen teacher driven through N
// training steps of a student (forward in eval mode, loss against its output, backward, Adam
// step, update_teacher) stays bit-identical, while the EMA mode moves it.
#include <gtest/gtest.h>

#include <cstring>

#include "detectors/lsf/teacher.h"
#include "lib/ops/ops.h"
#include "nn/layers.h"
#include "nn/optim/optimizer.h"
#include "nn/param_store.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::det;

namespace {

// Linear(2, 2) + BatchNorm1d(2): parameters and BN buffers.
std::shared_ptr<nn::Sequential> small_net(uint64_t seed) {
    Rng rng(seed);
    auto s = std::make_shared<nn::Sequential>();
    s->add(std::make_shared<nn::Linear>(2, 2, true, rng));
    s->add(std::make_shared<nn::BatchNorm1d>(2));
    return s;
}

void set(nn::Module& m, const std::string& name, const std::vector<float>& v) {
    for (nn::NamedTensor& t : m.state_dict())
        if (t.name == name) {
            ASSERT_EQ(t.tensor.numel(), int64_t(v.size())) << name;
            std::memcpy(t.tensor.raw(), v.data(), v.size() * sizeof(float));
            return;
        }
    FAIL() << "no tensor " << name;
}

std::vector<float> get(const nn::Module& m, const std::string& name) {
    for (const nn::NamedTensor& t : m.state_dict())
        if (t.name == name) return t.tensor.to(DType::f32).to_vector<float>();
    ADD_FAILURE() << "no tensor " << name;
    return {};
}

// Every state_dict tensor's bytes, concatenated (parameters and buffers).
std::vector<uint8_t> state_bytes(const nn::Module& m) {
    std::vector<uint8_t> out;
    for (const nn::NamedTensor& t : m.state_dict()) {
        const uint8_t* p = static_cast<const uint8_t*>(t.tensor.raw());
        out.insert(out.end(), p, p + t.tensor.nbytes());
    }
    return out;
}

}  // namespace

TEST(Teacher, EmaEqualsHandComputedUpdate) {
    auto t = small_net(1), s = small_net(2);
    set(*t, "0.weight", {1, 2, 3, 4});
    set(*t, "0.bias", {0, 0});
    set(*t, "1.weight", {1, 1});
    set(*t, "1.running_mean", {5, 5});
    set(*s, "0.weight", {3, 2, 1, 0});
    set(*s, "0.bias", {1, -1});
    set(*s, "1.weight", {2, 0});
    set(*s, "1.running_mean", {7, 7});
    ema_update(*t, *s, 0.75);  // t = 0.75 t + 0.25 s
    EXPECT_EQ(get(*t, "0.weight"), (std::vector<float>{1.5f, 2.0f, 2.5f, 3.0f}));
    EXPECT_EQ(get(*t, "0.bias"), (std::vector<float>{0.25f, -0.25f}));
    EXPECT_EQ(get(*t, "1.weight"), (std::vector<float>{1.25f, 0.75f}));
    EXPECT_EQ(get(*t, "1.running_mean"), (std::vector<float>{5, 5}));  // buffers are not averaged
    EXPECT_EQ(get(*s, "0.weight"), (std::vector<float>{3, 2, 1, 0}));  // the student is untouched
    // The default momentum 0.999 (rounded once from double).
    ema_update(*t, *s, 0.999);
    EXPECT_EQ(get(*t, "0.weight")[0], float(0.999 * 1.5 + 0.001 * 3));
}

TEST(Teacher, EmaRejectsMismatchedModels) {
    auto t = small_net(1);
    Rng rng(3);
    nn::Linear other(2, 3, true, rng);
    EXPECT_NE(lsf::test::error_of([&] { ema_update(*t, other, 0.9); }), "");
    EXPECT_NE(lsf::test::error_of([&] { ema_update(*t, *small_net(2), 1.5); }), "");
}

TEST(Teacher, FrozenTeacherIsBitIdenticalAfterSteps) {
    for (TeacherMode mode : {TeacherMode::Frozen, TeacherMode::Ema}) {
        SCOPED_TRACE(mode == TeacherMode::Frozen ? "frozen" : "ema");
        auto teacher = small_net(1), student = small_net(2);
        freeze_teacher(*teacher);
        EXPECT_FALSE(teacher->is_training());
        for (const nn::NamedTensor& p : teacher->named_parameters()) EXPECT_FALSE(p.tensor.requires_grad()) << p.name;
        const std::vector<uint8_t> before = state_bytes(*teacher);
        nn::ParamStore store(*student);
        nn::Adam opt(store, 0.05);
        student->train();
        for (int step = 0; step < 5; ++step) {
            Tensor x = lsf::test::randn({8, 2}, 100 + uint64_t(step), DType::f32);
            Tensor target = teacher->forward(x);  // a frozen teacher builds no graph
            EXPECT_FALSE(target.requires_grad());
            Tensor d = sub(student->forward(x), target);
            opt.zero_grad();
            lsf::backward(sum(mul(d, d)));
            opt.step();
            update_teacher(mode, *teacher, *student, 0.9);
        }
        for (const nn::NamedTensor& p : teacher->named_parameters()) EXPECT_FALSE(p.tensor.grad().defined()) << p.name;
        if (mode == TeacherMode::Frozen) {
            EXPECT_EQ(state_bytes(*teacher), before);
        } else {
            EXPECT_NE(state_bytes(*teacher), before);  // the same loop moves an EMA teacher
            EXPECT_EQ(get(*teacher, "1.running_mean"), (std::vector<float>{0, 0}));  // but never its BN buffers
        }
    }
}
