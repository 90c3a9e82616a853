// Module bookkeeping: OpenPCDet state_dict names from composition, parameter counts against
// docs/detectors.md, PyTorch-default initialisation bounds, train/eval behaviour of BatchNorm
// and Dropout against hand-computed statistics, and the ParamStore arena/grad views.
#include <gtest/gtest.h>

#include <cmath>

#include "lib/ops/ops.h"
#include "nn/layers.h"
#include "nn/param_store.h"

using namespace lsf;
using namespace lsf::nn;

namespace {
// OpenPCDet's BaseBEVBackbone (pcdet/models/backbones_2d/base_bev_backbone.py) layer for layer.
struct MiniBEVBackbone : Module {
    std::shared_ptr<ModuleList<Sequential>> blocks, deblocks;
    MiniBEVBackbone(int64_t c_in, const std::vector<int>& layer_nums, const std::vector<int>& strides,
                    const std::vector<int64_t>& filters, const std::vector<int>& up_strides,
                    const std::vector<int64_t>& up_filters, Rng& rng)
        : Module("BaseBEVBackbone") {
        blocks = register_module("blocks", std::make_shared<ModuleList<Sequential>>());
        deblocks = register_module("deblocks", std::make_shared<ModuleList<Sequential>>());
        std::vector<int64_t> c_ins{c_in, filters[0]};
        for (size_t i = 0; i < layer_nums.size(); ++i) {
            auto b = std::make_shared<Sequential>();
            b->add(std::make_shared<ZeroPad2d>(1));
            b->add(std::make_shared<Conv2d>(c_ins[i], filters[i], 3, strides[i], 0, false, rng));
            b->add(std::make_shared<BatchNorm2d>(filters[i]));
            b->add(std::make_shared<ReLU>());
            for (int k = 0; k < layer_nums[i]; ++k) {
                b->add(std::make_shared<Conv2d>(filters[i], filters[i], 3, 1, 1, false, rng));
                b->add(std::make_shared<BatchNorm2d>(filters[i]));
                b->add(std::make_shared<ReLU>());
            }
            blocks->add(b);
            auto d = std::make_shared<Sequential>();
            d->add(std::make_shared<ConvTranspose2d>(filters[i], up_filters[i], up_strides[i], up_strides[i], 0, false,
                                                     rng));
            d->add(std::make_shared<BatchNorm2d>(up_filters[i]));
            d->add(std::make_shared<ReLU>());
            deblocks->add(d);
        }
    }
};
struct Detector : Module {
    std::shared_ptr<MiniBEVBackbone> backbone_2d;
    explicit Detector(Rng& rng) : Module("SECONDNet") {
        backbone_2d = register_module(
            "backbone_2d", std::make_shared<MiniBEVBackbone>(256, std::vector<int>{5, 5}, std::vector<int>{1, 2},
                                                             std::vector<int64_t>{128, 256}, std::vector<int>{1, 2},
                                                             std::vector<int64_t>{256, 256}, rng));
    }
};
}  // namespace

TEST(Module, OpenPCDetStateDictNamesAndCounts) {
    Rng rng(1);
    Detector det(rng);
    std::vector<NamedTensor> sd = det.state_dict();
    // PyTorch order: a module's parameters, then its buffers, then its children.
    ASSERT_GE(sd.size(), 7u);
    EXPECT_EQ(sd[0].name, "backbone_2d.blocks.0.1.weight");
    EXPECT_EQ(sd[0].tensor.shape(), (Shape{128, 256, 3, 3}));
    EXPECT_EQ(sd[1].name, "backbone_2d.blocks.0.2.weight");
    EXPECT_EQ(sd[2].name, "backbone_2d.blocks.0.2.bias");
    EXPECT_EQ(sd[3].name, "backbone_2d.blocks.0.2.running_mean");
    EXPECT_EQ(sd[4].name, "backbone_2d.blocks.0.2.running_var");
    EXPECT_EQ(sd[5].name, "backbone_2d.blocks.0.2.num_batches_tracked");
    EXPECT_EQ(sd[5].tensor.dtype(), DType::i64);
    EXPECT_EQ(sd[5].tensor.dim(), 0);
    EXPECT_EQ(sd[6].name, "backbone_2d.blocks.0.4.weight");
    EXPECT_EQ(sd.back().name, "backbone_2d.deblocks.1.1.num_batches_tracked");
    bool found = false;
    for (const NamedTensor& t : sd)
        if (t.name == "backbone_2d.deblocks.1.0.weight") {
            found = true;
            EXPECT_EQ(t.tensor.shape(), (Shape{256, 256, 2, 2}));
        }
    EXPECT_TRUE(found);
    // docs/detectors.md: blocks 1,033,728 + 3,247,104, deblocks 33,280 + 262,656 = 4,576,768.
    EXPECT_EQ(det.backbone_2d->blocks->operator[](0).num_parameters(), 1033728);
    EXPECT_EQ(det.backbone_2d->deblocks->operator[](1).num_parameters(), 262656);
    EXPECT_EQ(det.num_parameters(), 4576768);
    // Per block 6 convs (weight) + 6 BNs (weight, bias) = 18; per deblock 1 + 2 = 3.
    EXPECT_EQ(det.named_parameters().size(), 2u * 18 + 2u * 3);
    EXPECT_EQ(det.named_buffers().size(), 3u * (2 * 6 + 2));
}

TEST(Module, RegistryRulesAndFreezing) {
    Rng rng(2);
    Sequential s({std::make_shared<Linear>(3, 4, true, rng), std::make_shared<ReLU>(),
                  std::make_shared<Linear>(4, 2, false, rng)});
    std::vector<NamedTensor> p = s.named_parameters();
    ASSERT_EQ(p.size(), 3u);
    EXPECT_EQ(p[0].name, "0.weight");
    EXPECT_EQ(p[1].name, "0.bias");
    EXPECT_EQ(p[2].name, "2.weight");
    EXPECT_EQ(s.num_parameters(), 3 * 4 + 4 + 4 * 2);
    EXPECT_EQ(s.named_parameters("model")[0].name, "model.0.weight");
    auto mods = s.named_modules();
    ASSERT_EQ(mods.size(), 4u);
    EXPECT_EQ(mods[3].first, "2");
    EXPECT_EQ(mods[3].second->type_name(), "Linear");
    Module m("Test");
    m.register_parameter("w", Tensor::zeros({2}));
    EXPECT_THROW(m.register_parameter("w", Tensor::zeros({2})), Error);
    EXPECT_THROW(m.register_buffer("a.b", Tensor::zeros({2})), Error);
    EXPECT_THROW(m.register_parameter("i", Tensor::zeros({2}, DType::i64)), Error);
    EXPECT_THROW(s.child("7"), Error);
    s[0].requires_grad_(false);
    EXPECT_EQ(s.num_parameters(true), 4 * 2);
    EXPECT_NE(s.summary().find("0.weight"), std::string::npos);
    EXPECT_THROW(s.forward(Tensor::zeros({5, 4})), Error);  // shape checked at entry: wants (N, 3)
}

TEST(Module, PyTorchDefaultInitBounds) {
    Rng rng(3);
    Linear lin(100, 50, true, rng);
    const float* w = lin.weight.data<float>();
    double mx = 0, s2 = 0;
    for (int64_t i = 0; i < lin.weight.numel(); ++i) {
        mx = std::max(mx, double(std::fabs(w[i])));
        s2 += double(w[i]) * w[i];
    }
    // kaiming_uniform_(a = sqrt(5)) = U(-1/sqrt(fan_in), 1/sqrt(fan_in)) = U(-0.1, 0.1): var = 0.01 / 3.
    EXPECT_LE(mx, 0.1);
    EXPECT_GT(mx, 0.099);
    EXPECT_NEAR(s2 / double(lin.weight.numel()), 0.01 / 3, 0.0003);
    for (int64_t i = 0; i < 50; ++i) EXPECT_LE(std::fabs(lin.bias.data<float>()[i]), 0.1f);
    // ConvTranspose2d weight (C_in, C_out, k, k): PyTorch's fan_in is C_out * k * k = 6 * 4.
    ConvTranspose2d ct(4, 6, 2, 2, 0, true, rng);
    double b = 1.0 / std::sqrt(24.0), cmx = 0;
    for (int64_t i = 0; i < ct.weight.numel(); ++i) cmx = std::max(cmx, double(std::fabs(ct.weight.data<float>()[i])));
    EXPECT_LE(cmx, b);
    EXPECT_GT(cmx, 0.8 * b);
    // Same seed, same model.
    Rng r1(9), r2(9);
    Conv2d c1(3, 8, 3, 1, 1, true, r1), c2(3, 8, 3, 1, 1, true, r2);
    EXPECT_EQ(c1.weight.to_vector<float>(), c2.weight.to_vector<float>());
    EXPECT_EQ(c1.bias.to_vector<float>(), c2.bias.to_vector<float>());
}

TEST(Module, BatchNormTrainEvalHandComputed) {
    BatchNorm1d bn(2);  // eps 1e-3, momentum 0.01 (OpenPCDet)
    EXPECT_DOUBLE_EQ(bn.eps, 1e-3);
    EXPECT_DOUBLE_EQ(bn.momentum, 0.01);
    Tensor x = Tensor::from_vector<float>({1, 2, 3, 6, 5, 10, 7, 2}, {4, 2});
    // Channel 0: 1,3,5,7 -> mean 4, biased var 5, unbiased 20/3. Channel 1: 2,6,10,2 -> 5, 11, 44/3.
    Tensor y = bn.forward(x);
    const float* py = y.data<float>();
    EXPECT_NEAR(py[0], (1 - 4) / std::sqrt(5 + 1e-3), 1e-5);
    EXPECT_NEAR(py[3], (6 - 5) / std::sqrt(11 + 1e-3), 1e-5);
    EXPECT_NEAR(bn.running_mean.data<float>()[0], 0.01 * 4, 1e-7);
    EXPECT_NEAR(bn.running_mean.data<float>()[1], 0.01 * 5, 1e-7);
    EXPECT_NEAR(bn.running_var.data<float>()[0], 0.99 + 0.01 * 20.0 / 3, 1e-6);
    EXPECT_NEAR(bn.running_var.data<float>()[1], 0.99 + 0.01 * 44.0 / 3, 1e-6);
    EXPECT_EQ(bn.num_batches_tracked.data<int64_t>()[0], 1);
    // The registry sees the same buffers (state_dict is what a checkpoint saves).
    EXPECT_NEAR(bn.state_dict()[2].tensor.data<float>()[0], 0.04, 1e-7);
    bn.eval();
    Tensor z = bn.forward(x);
    const double rm = 0.04, rv = 0.99 + 0.01 * 20.0 / 3;
    EXPECT_NEAR(z.data<float>()[0], (1 - rm) / std::sqrt(rv + 1e-3), 1e-5);
    EXPECT_EQ(bn.num_batches_tracked.data<int64_t>()[0], 1);  // eval does not count
    EXPECT_NEAR(bn.running_mean.data<float>()[0], 0.04, 1e-7);
    EXPECT_THROW(bn.forward(Tensor::zeros({4, 3})), Error);
}

TEST(Module, DropoutOnlyInTraining) {
    Dropout d(0.5, 7);
    Tensor x = Tensor::ones({1000});
    Tensor y = d.forward(x);
    int zeros = 0;
    for (float v : y.to_vector<float>()) {
        EXPECT_TRUE(v == 0.0f || std::fabs(v - 2.0f) < 1e-6f);
        zeros += v == 0.0f;
    }
    EXPECT_GT(zeros, 400);
    EXPECT_LT(zeros, 600);
    d.eval();
    EXPECT_EQ(d.forward(x).to_vector<float>(), x.to_vector<float>());
}

TEST(ParamStore, ArenaViewsAndGradAccumulation) {
    Rng rng(4);
    Sequential s({std::make_shared<Linear>(3, 5, true, rng), std::make_shared<ReLU>(),
                  std::make_shared<Linear>(5, 1, true, rng)});
    auto& l0 = static_cast<Linear&>(s[0]);
    std::vector<float> w_before = l0.weight.to_vector<float>();
    ParamStore store(s);
    ASSERT_EQ(store.slots().size(), 4u);
    EXPECT_EQ(store.num_parameters(), s.num_parameters());
    EXPECT_EQ(store.arena_size(), 16 + 16 + 16 + 16);   // each segment padded to 64 bytes
    EXPECT_EQ(l0.weight.to_vector<float>(), w_before);  // data moved, values kept
    EXPECT_EQ(l0.weight.raw(), static_cast<void*>(store.data()));
    EXPECT_EQ(reinterpret_cast<uintptr_t>(l0.bias.raw()) % 64, 0u);
    Tensor x = Tensor::from_vector<float>({1, -2, 3, 0.5f, 1, -1}, {2, 3});
    Tensor loss = sum(s.forward(x));
    backward(loss);
    // The gradient landed in the grad arena; a second backward accumulates ("+=").
    const ParamSlot* sb = store.find("2.bias");
    ASSERT_NE(sb, nullptr);
    EXPECT_FLOAT_EQ(store.grad()[sb->offset], 2.0f);  // d sum / d b = batch size
    EXPECT_EQ(static_cast<Linear&>(s[2]).bias.grad().raw(), static_cast<void*>(store.grad() + sb->offset));
    backward(sum(s.forward(x)));
    EXPECT_FLOAT_EQ(store.grad()[sb->offset], 4.0f);
    store.zero_grad();
    EXPECT_FLOAT_EQ(store.grad()[sb->offset], 0.0f);
    EXPECT_NO_THROW(store.check_attached());
    l0.weight.zero_grad();  // drops the view: the optimizer would no longer see its gradient
    EXPECT_THROW(store.check_attached(), Error);
    store.zero_grad();  // re-attaches
    EXPECT_NO_THROW(store.check_attached());
}
