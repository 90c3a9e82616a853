// SECONDNet end to end on a tiny config (sim/second.yaml shrunk with --set overrides): the data
// processor, state_dict names and parameter counts of the published configs, a forward/backward
// whose gradients reach the 3-D backbone, a few Adam steps lowering the loss, post-processing, and
// run-to-run determinism; the bf16 inference option (set_inference_precision) against f32.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <tuple>

#include "detectors/config/config.h"
#include "detectors/config/grid_info.h"
#include "detectors/datasets/processor/data_processor.h"
#include "detectors/second_net.h"
#include "../test_util.h"
#include "lib/autograd/autograd.h"
#include "lib/core/cpu_features.h"
#include "lib/ops/ops.h"
#include "nn/optim/optimizer.h"
#include "nn/param_store.h"

using namespace lsf;
using namespace lsf::det;

namespace {

const std::string kCfgs = std::string(LSF_SOURCE_DIR) + "/data/cfgs/";

DetectorConfig tiny_second() {
    DetectorConfig c = load_config(kCfgs + "sim/second.yaml");
    apply_overrides(c, {"DATA_CONFIG.POINT_CLOUD_RANGE=0,-12.8,-3,25.6,12.8,1",
                        "MODEL.BACKBONE_3D.NUM_FILTERS=4,8,16,16,32", "MODEL.MAP_TO_BEV.NUM_BEV_FEATURES=64",
                        "MODEL.BACKBONE_2D.LAYER_NUMS=1,1", "MODEL.BACKBONE_2D.NUM_FILTERS=16,32",
                        "MODEL.BACKBONE_2D.NUM_UPSAMPLE_FILTERS=32,32"});
    return c;
}

// A ground plane plus the surface of one car-sized box; intensity 0.5.
FrameData synthetic_frame(float cx, float cy, float yaw, uint64_t seed) {
    FrameData f;
    f.num_point_features = 4;
    Rng rng(seed);
    for (int i = 0; i < 3000; ++i) {
        const float x = float(rng.uniform(0.5, 25)), y = float(rng.uniform(-12, 12));
        f.points.insert(f.points.end(), {x, y, -1.75f + float(rng.uniform(-0.03, 0.03)), 0.5f});
    }
    const float c = std::cos(yaw), s = std::sin(yaw);
    for (int i = 0; i < 800; ++i) {
        float u = float(rng.uniform(-1.95, 1.95)), v = float(rng.uniform(-0.8, 0.8)), z = float(rng.uniform(-1.7, -0.2));
        if (i % 2) v = v > 0 ? 0.8f : -0.8f;  // side walls
        f.points.insert(f.points.end(), {cx + u * c - v * s, cy + u * s + v * c, z, 0.5f});
    }
    f.gt.boxes = {cx, cy, -0.95f, 3.9f, 1.6f, 1.56f, yaw};
    f.gt.labels = {1};
    return f;
}

}  // namespace

TEST(DataProcessor, CropsShufflesAndVoxelises) {
    DetectorConfig c = tiny_second();
    FrameData f = synthetic_frame(8, 0, 0.3f, 1);
    f.points.insert(f.points.end(), {30.f, 0.f, -1.f, 0.5f, 5.f, 20.f, -1.f, 0.5f});  // outside x, outside y
    GtBoxes outside;
    f.gt.boxes.insert(f.gt.boxes.end(), {40.f, 0.f, -1.f, 3.9f, 1.6f, 1.56f, 0.f});  // no corner in range
    f.gt.labels.push_back(1);
    const size_t n_before = f.points.size() / 4;
    Rng rng(7);
    const sparse::VoxelConfig vc = voxel_config(c, grid_info(c));
    process_frame(c, vc, true, rng, f);
    EXPECT_EQ(f.points.size() / 4, n_before - 2);
    EXPECT_EQ(f.gt.count(), 1);
    EXPECT_GT(f.voxels.num_voxels, 1000);
    EXPECT_LE(f.voxels.num_voxels, voxel_processor(c).max_number_of_voxels.train);
    const auto g = vc.grid.grid_size;
    EXPECT_EQ(g[0], 256);
    EXPECT_EQ(g[1], 256);
    EXPECT_EQ(g[2], 40);
    // same seed, same shuffle, same voxels
    FrameData f2 = synthetic_frame(8, 0, 0.3f, 1);
    Rng rng2(7);
    process_frame(c, vc, true, rng2, f2);
    EXPECT_EQ(f2.voxels.coords, f.voxels.coords);
}

TEST(GridInfo, MatchesWhatTheBackbonesProduce) {
    const DetectorConfig c = tiny_second();
    Rng rng(2);
    SECONDNet net(c, rng);
    net.eval();
    const sparse::GridInfo& g = net.grid();
    FrameData f = synthetic_frame(8, 0, 0.3f, 1);
    Rng data_rng(1);
    process_frame(c, voxel_config(c, g), false, data_rng, f);
    const SECONDNetOutput o = net.forward({&f.voxels});
    EXPECT_EQ(o.backbone_3d.out.spatial_shape, VoxelBackBone8x::output_shape(g.sparse_shape()));
    EXPECT_EQ(o.backbone_3d.out.spatial_shape, (sparse::Int3{2, 32, 32}));  // 256 x 256 x 41 over (16, 8, 8)
    EXPECT_EQ(VoxelBackBone8x::stride(), (sparse::Int3{16, 8, 8}));
    EXPECT_EQ(o.spatial_features.size(3), 32);
    const Tensor& m = o.backbone_2d.spatial_features_2d;
    EXPECT_EQ(m.size(3), g.bev_size[0]);
    EXPECT_EQ(m.size(2), g.bev_size[1]);
    // bev_deblock_sizes against the layers themselves, odd sizes included.
    for (const auto& [stride, up] : {std::pair<int, int>{2, 1}, {2, 2}, {3, 1}, {3, 3}, {1, 1}}) {
        BaseBEVBackboneConfig b;
        b.layer_nums = {0};
        b.layer_strides = {stride};
        b.num_filters = {4};
        b.upsample_strides = {up};
        b.num_upsample_filters = {4};
        Rng r(3);
        BaseBEVBackbone bev(b, 2, r);
        bev.eval();
        for (const auto& [w, h] : {std::pair<int64_t, int64_t>{13, 10}, {7, 7}, {16, 11}}) {
            const Tensor y = bev.forward(Tensor::zeros({1, 2, h, w})).spatial_features_2d;
            const auto s = bev_deblock_sizes(b, w, h);
            EXPECT_EQ(y.size(3), s[0][0]) << stride << " " << up << " " << w;
            EXPECT_EQ(y.size(2), s[0][1]) << stride << " " << up << " " << h;
        }
    }
}

TEST(SecondNet, PublishedConfigParameterCountsAndNames) {
    DetectorConfig c = load_config(kCfgs + "kitti_models/second.yaml");
    Rng rng(0);
    VoxelBackBone8x b(c.model.backbone_3d, 4, grid_info(c), rng);
    EXPECT_EQ(b.num_parameters(), 711872);  // docs/detectors.md, C_in = 4
    EXPECT_EQ(b.sparse_shape(), (sparse::Int3{41, 1600, 1408}));
    std::vector<std::string> names;
    for (const auto& t : b.state_dict()) names.push_back(t.name);
    EXPECT_EQ(names.front(), "conv_input.0.weight");
    for (const char* k : {"conv1.0.0.weight", "conv2.0.0.weight", "conv2.2.1.running_var", "conv4.1.0.weight",
                          "conv_out.0.weight", "conv_out.1.num_batches_tracked"})
        EXPECT_NE(std::find(names.begin(), names.end(), k), names.end()) << k;
    // The whole SECOND of the published config: 3-D 711,872 + 2-D 4,576,768 + 3-class head 36,936
    // (the parts are counted in this file and test_anchor_head.cpp); OpenPCDet's 5.33 M.
    Rng rng_net(0);
    SECONDNet net(c, rng_net);
    EXPECT_EQ(net.num_parameters(), 5325576);
}

TEST(SecondNet, TinyTrainingStepsLowerTheLossAndDetect) {
    DetectorConfig c = tiny_second();
    Rng rng(42);
    SECONDNet net(c, rng);
    std::vector<std::string> names;
    for (const auto& t : net.state_dict()) names.push_back(t.name);
    EXPECT_EQ(names.front(), "backbone_3d.conv_input.0.weight");
    EXPECT_NE(std::find(names.begin(), names.end(), "dense_head.conv_cls.weight"), names.end());
    EXPECT_NE(std::find(names.begin(), names.end(), "backbone_2d.deblocks.0.0.weight"), names.end());

    std::vector<FrameData> frames = {synthetic_frame(8, 2, 0.3f, 1), synthetic_frame(15, -4, -1.2f, 2)};
    Rng data_rng(3);
    for (auto& f : frames) process_frame(c, voxel_config(c, net.grid()), true, data_rng, f);
    std::vector<const sparse::Voxels*> vox = {&frames[0].voxels, &frames[1].voxels};
    std::vector<GtBoxes> gt = {frames[0].gt, frames[1].gt};

    nn::ParamStore store(net);
    nn::Adam adam(store, 0.003, 0.9, 0.99);
    std::vector<double> losses;
    for (int step = 0; step < 8; ++step) {
        adam.zero_grad();
        SECONDNetOutput o = net.forward(vox);
        ASSERT_EQ(o.spatial_features.shape(), (Shape{2, 64, 32, 32}));
        ASSERT_EQ(o.backbone_2d.spatial_features_2d.shape(), (Shape{2, 64, 32, 32}));
        RpnLoss l = net.loss(o, gt);
        losses.push_back(l.total.item());
        ASSERT_TRUE(std::isfinite(losses.back()));
        EXPECT_GT(l.loc.item(), 0.0);
        backward(l.total);
        if (step == 0) {  // the gradient reaches the first sparse conv
            double g = 0;
            for (float v : net.named_parameters().front().tensor.grad().to_vector<float>()) g += std::abs(v);
            EXPECT_GT(g, 0.0);
        }
        adam.step();
    }
    EXPECT_LT(losses.back(), 0.7 * losses.front()) << losses.front() << " -> " << losses.back();

    net.eval();
    SECONDNetOutput o = net.forward(vox);
    std::vector<Detections> d = net.post_processing(o);
    ASSERT_EQ(d.size(), 2u);
    for (const Detections& det : d) {
        EXPECT_LE(det.boxes.size(), 500u);
        for (size_t i = 1; i < det.scores.size(); ++i) EXPECT_GE(det.scores[i - 1], det.scores[i]);
        for (float s : det.scores) EXPECT_GE(s, 0.1f);
    }
}

TEST(SecondNet, SameSeedSameLoss) {
    DetectorConfig c = tiny_second();
    double first = 0;
    for (int run = 0; run < 2; ++run) {
        Rng rng(5);
        SECONDNet net(c, rng);
        FrameData f = synthetic_frame(10, 0, 0.f, 9);
        Rng data_rng(1);
        process_frame(c, voxel_config(c, net.grid()), true, data_rng, f);
        const double l = net.loss(net.forward({&f.voxels}), {f.gt}).total.item();
        if (run == 0) first = l;
        else EXPECT_EQ(l, first);
    }
}

// The embedders' API of the bf16 path (docs/performance.md): SECONDNet::set_inference_precision.
// Without the CPU feature (forced off) bf16 is refused and f32 kept; with it, the eval forward's head
// outputs stay f32 and match the f32 forward within the bf16 tolerance, and training-mode forwards
// are unaffected (f32).
TEST(SecondNet, Bf16InferencePrecision) {
    DetectorConfig c = tiny_second();
    Rng rng(43);
    SECONDNet net(c, rng);
    std::vector<FrameData> frames = {synthetic_frame(8, 2, 0.3f, 1)};
    Rng data_rng(3);
    process_frame(c, voxel_config(c, net.grid()), false, data_rng, frames[0]);
    const std::vector<const sparse::Voxels*> vox = {&frames[0].voxels};

    setenv("LSF_FORCE_NO_BF16", "1", 1);
    EXPECT_THROW(net.set_inference_precision(nn::Precision::bf16), Error);
    unsetenv("LSF_FORCE_NO_BF16");
    EXPECT_EQ(net.inference_precision(), nn::Precision::f32);
    if (!cpu_has_avx512_bf16()) GTEST_SKIP() << "no AVX512_BF16 on this CPU";

    net.eval();
    NoGradGuard ng;
    const SECONDNetOutput f32 = net.forward(vox);
    net.set_inference_precision(nn::Precision::bf16);
    EXPECT_EQ(net.inference_precision(), nn::Precision::bf16);
    const SECONDNetOutput bf = net.forward(vox);
    ASSERT_EQ(bf.rpn.cls_preds.dtype(), DType::f32);
    ASSERT_EQ(bf.rpn.box_preds.dtype(), DType::f32);
    EXPECT_EQ(test::max_abs_diff(bf.spatial_features, f32.spatial_features), 0.0) << "the 3-D part stays f32";
    // The synthetic frame's BEV features are tiny at initialisation (the head outputs are its biases):
    // compare the 2-D stages on a unit-scale BEV map instead.
    const Tensor x = test::randn({1, 64, 32, 32}, 5, DType::f32);
    const Backbone2dOutput m16 = net.backbone_2d().forward(x);
    const DenseHeadOutput h16 = net.dense_head().forward(m16.spatial_features_2d);
    net.set_inference_precision(nn::Precision::f32);
    const Backbone2dOutput m32 = net.backbone_2d().forward(x);
    const DenseHeadOutput h32 = net.dense_head().forward(m32.spatial_features_2d);
    // Heads on the same (f32) map: their own bf16 error only, without the backbone's.
    net.set_inference_precision(nn::Precision::bf16);
    const DenseHeadOutput h16_same = net.dense_head().forward(m32.spatial_features_2d);
    net.set_inference_precision(nn::Precision::f32);
    for (const auto& [name, a, b] : {std::tuple<const char*, const Tensor*, const Tensor*>{
                                         "spatial_features_2d", &m16.spatial_features_2d, &m32.spatial_features_2d},
                                     {"cls_preds", &h16.cls_preds, &h32.cls_preds},
                                     {"box_preds", &h16.box_preds, &h32.box_preds},
                                     {"box_preds (head alone)", &h16_same.box_preds, &h32.box_preds}}) {
        const double scale = test::max_abs(*b), err = test::max_abs_diff(*a, *b);
        std::printf("[SECONDNet bf16] %s: max |bf16 - f32| = %.2e of max %.2e\n", name, err, scale);
        EXPECT_GT(err, 0.0) << name << ": bf16 did not run";
        EXPECT_LE(err, 2e-2 * scale) << name;
    }
    net.set_inference_precision(nn::Precision::f32);
    const SECONDNetOutput again = net.forward(vox);
    EXPECT_EQ(test::max_abs_diff(again.rpn.box_preds, f32.rpn.box_preds), 0.0) << "f32 is unchanged";
}

// The embedders' API of the int8 path (docs/performance.md, "int8 inference"): refused without the
// CPU feature (forced off), refused before a calibration, and as a training precision; calibrated
// on two unit-scale BEV maps, the BEV backbone's output stays f32 and within the int8 tolerance of
// f32 (3e-2 of its scale), the head runs f32 on it, and f32 is unchanged afterwards.
TEST(SecondNet, Int8InferencePrecision) {
    DetectorConfig c = tiny_second();
    Rng rng(47);
    SECONDNet net(c, rng);
    setenv("LSF_FORCE_NO_VNNI", "1", 1);
    EXPECT_THROW(net.set_inference_precision(nn::Precision::int8), Error);
    unsetenv("LSF_FORCE_NO_VNNI");
    EXPECT_EQ(net.inference_precision(), nn::Precision::f32);
    EXPECT_THROW(net.set_train_precision(nn::Precision::int8), Error);
    if (!cpu_has_avx512_vnni()) GTEST_SKIP() << "no AVX512_VNNI on this CPU";
    EXPECT_THROW(net.set_inference_precision(nn::Precision::int8), Error) << "int8 before a calibration";

    net.eval();
    NoGradGuard ng;
    auto bev = [](uint64_t seed) {  // post-ReLU like HeightCompression's output
        Tensor x = test::randn({1, 64, 32, 32}, seed, DType::f32);
        for (int64_t i = 0; i < x.numel(); ++i) x.data<float>()[i] = std::max(0.f, x.data<float>()[i]);
        return x;
    };
    const Tensor x = bev(5);
    const Backbone2dOutput m32 = net.backbone_2d().forward(x);
    nn::Int8Pyramid& q = net.backbone_2d().int8();
    q.begin_calibration();
    for (uint64_t s : {6, 7}) net.backbone_2d().forward(bev(s));
    q.end_calibration();
    q.set_calibration(nn::Int8Calibration(q.calibration()), "BaseBEVBackbone");
    EXPECT_EQ(q.calibration().frames, 2);
    net.set_inference_precision(nn::Precision::int8);
    EXPECT_EQ(net.inference_precision(), nn::Precision::int8);
    const Backbone2dOutput m8 = net.backbone_2d().forward(x);
    const DenseHeadOutput h8 = net.dense_head().forward(m8.spatial_features_2d);
    ASSERT_EQ(m8.spatial_features_2d.dtype(), DType::f32);
    ASSERT_EQ(h8.box_preds.dtype(), DType::f32);
    const double scale = test::max_abs(m32.spatial_features_2d),
                 err = test::max_abs_diff(m8.spatial_features_2d, m32.spatial_features_2d);
    std::printf("[SECONDNet int8] spatial_features_2d: max |int8 - f32| = %.2e of max %.2e\n", err, scale);
    EXPECT_GT(err, 0.0) << "int8 did not run";
    EXPECT_LE(err, 3e-2 * scale);
    net.set_inference_precision(nn::Precision::f32);
    const Backbone2dOutput again = net.backbone_2d().forward(x);
    EXPECT_EQ(test::max_abs_diff(again.spatial_features_2d, m32.spatial_features_2d), 0.0) << "f32 is unchanged";
}
