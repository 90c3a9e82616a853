// Checkpoints never hold non-finite values: save_checkpoint refuses a model whose weight or
// BatchNorm buffer (running_var = inf, what one absurd input point makes) is NaN / Inf, the loaders
// refuse such a file (written bypassing the check) naming the tensor, and a directory given as
// the checkpoint path is a clear error (it used to end in std::bad_alloc).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "nn/checkpoint.h"
#include "nn/layers.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::nn;
using lsf::test::error_of;
namespace fs = std::filesystem;

namespace {

std::shared_ptr<Sequential> bn_model() {
    Rng rng(3);
    return std::make_shared<Sequential>(std::vector<std::shared_ptr<Layer>>{
        std::make_shared<Linear>(3, 4, true, rng), std::make_shared<BatchNorm1d>(4), std::make_shared<ReLU>()});
}

// Sets element 0 of the state entry `name` (shared storage) to v.
void poke(Module& m, const std::string& name, float v) {
    for (NamedTensor& t : m.state_dict())
        if (t.name == name) t.tensor.data<float>()[0] = v;
}

struct Tmp {
    std::string dir = (fs::temp_directory_path() / ("lsf_test_ckpt_finite_" + std::to_string(getpid()))).string();
    Tmp() { fs::create_directories(dir); }
    ~Tmp() { fs::remove_all(dir); }
};

}  // namespace

TEST(CheckpointFinite, SaveRefusesNonFiniteWeightsAndBuffers) {
    Tmp t;
    for (const char* name : {"1.running_var", "0.weight", "1.bias"}) {
        auto m = bn_model();
        poke(*m, name, name[2] == 'r' ? std::numeric_limits<float>::infinity() : std::nanf(""));
        const std::string path = t.dir + "/c.lsf";
        const std::string msg = error_of([&] { save_checkpoint(path, *m, nullptr, TrainState{}); });
        EXPECT_NE(msg.find("not written"), std::string::npos) << msg;
        EXPECT_NE(msg.find(std::string("'model_state/") + name + "' holds 1 non-finite value"), std::string::npos) << msg;
        EXPECT_FALSE(fs::exists(path));
        EXPECT_TRUE(fs::is_empty(t.dir));  // no temporary file left either
    }
    auto ok = bn_model();
    EXPECT_NO_THROW(save_checkpoint(t.dir + "/ok.lsf", *ok, nullptr, TrainState{}));
}

TEST(CheckpointFinite, LoadersRefuseAFileWithNonFiniteState) {
    Tmp t;
    auto m = bn_model();
    CheckpointData d;
    for (const NamedTensor& e : m->state_dict()) d.tensors.push_back({"model_state/" + e.name, e.tensor.clone()});
    for (NamedTensor& e : d.tensors)
        if (e.name == "model_state/1.running_var") e.tensor.data<float>()[2] = std::numeric_limits<float>::infinity();
    d.tensors.push_back({"epoch", Tensor::scalar<int64_t>(1)});
    d.tensors.push_back({"it", Tensor::scalar<int64_t>(4)});
    const std::string path = t.dir + "/poisoned.lsf";
    checkpoint_write(path, d);  // the raw writer: what an older build wrote
    auto fresh = bn_model();
    const std::vector<float> before = fresh->state_dict()[0].tensor.to_vector<float>();
    std::string msg = error_of([&] { load_model_state(path, *fresh); });
    EXPECT_NE(msg.find("'1.running_var' holds 1 non-finite value (NaN/Inf)"), std::string::npos) << msg;
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    msg = error_of([&] { load_checkpoint(path, *fresh, nullptr); });
    EXPECT_NE(msg.find("'1.running_var' holds 1 non-finite value"), std::string::npos) << msg;
    EXPECT_EQ(fresh->state_dict()[0].tensor.to_vector<float>(), before);  // nothing modified
}

TEST(CheckpointFinite, FindNonFiniteCountsAndNames) {
    auto m = bn_model();
    EXPECT_FALSE(find_non_finite(m->state_dict()).any());
    poke(*m, "0.bias", std::nanf(""));
    poke(*m, "1.running_mean", -std::numeric_limits<float>::infinity());
    const NonFiniteReport r = find_non_finite(m->state_dict());
    EXPECT_EQ(r.name, "0.bias");
    EXPECT_EQ(r.count, 1);
    EXPECT_EQ(r.tensors, 2);
    EXPECT_EQ(r.str(), "'0.bias' holds 1 non-finite value (NaN/Inf) (+1 more tensor)");
}

TEST(CheckpointFinite, DirectoryIsAClearError) {
    Tmp t;
    const std::string msg = error_of([&] { checkpoint_read(t.dir); });
    EXPECT_EQ(msg.rfind("checkpoint '" + t.dir + "' is a directory, not a checkpoint file", 0), 0u) << msg;
}
