// PV-RCNN's first half (docs/detectors.md): VoxelSetAbstraction (MODEL.PFE) and PointHeadSimple
// (MODEL.POINT_HEAD). Parameter counts of the published configs and OpenPCDet's state_dict names,
// the config keys, the BEV source against a map whose values are linear in the pixel (bilinear
// sampling is exact there), keypoints deterministic and thread-count independent, the point
// targets by hand (inside, ignore band, outside, other frame), the focal loss by hand, and float64
// finite differences of the VSA fusion path on a few keypoints and of the point head loss.
// PyTorch golden values: tests/golden/test_golden_pv.cpp.
#include <gtest/gtest.h>

#include <cmath>

#include "detectors/backbones_3d/pfe/voxel_set_abstraction.h"
#include "detectors/config/config.h"
#include "detectors/dense_heads/point_head_simple.h"
#include "lib/ops/ops.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::det;

namespace {

const std::vector<int64_t> kConvChannels = {16, 32, 64, 64};

sparse::GridInfo kitti_grid() { return sparse::make_grid_info({0, -40, -3, 70.4, 40, 1}, {0.05, 0.05, 0.1}, 8); }

// A small grid: 6.4 x 8 x 2 m, 0.1 m voxels (z 0.2 m), BEV map 8 (x) x 10 (y) at stride 8.
sparse::GridInfo small_grid() { return sparse::make_grid_info({0, -4, -1, 6.4, 4, 1}, {0.1, 0.1, 0.2}, 8); }

Tensor uniform_points(int64_t n, uint64_t seed, float x1, float y0, float y1, float z0, float z1) {
    Rng rng(seed);
    Tensor t = Tensor::empty({n, 3}, DType::f32);
    float* p = t.data<float>();
    for (int64_t i = 0; i < n; ++i) {
        p[i * 3] = float(rng.uniform()) * x1;
        p[i * 3 + 1] = y0 + float(rng.uniform()) * (y1 - y0);
        p[i * 3 + 2] = z0 + float(rng.uniform()) * (z1 - z0);
    }
    return t;
}

// The voxels (stride s) the points fall in, unique, frame by frame: a sparse tensor with f64 features.
sparse::SparseTensor voxels_of(const Tensor& xyz, const std::vector<int64_t>& cnt, const sparse::GridInfo& g, int s,
                               int64_t channels, uint64_t seed) {
    std::vector<int32_t> ind;
    std::set<std::array<int32_t, 4>> seen;
    const float* p = xyz.data<float>();
    int64_t row = 0;
    for (size_t b = 0; b < cnt.size(); ++b)
        for (int64_t i = 0; i < cnt[b]; ++i, ++row) {
            std::array<int32_t, 4> k = {int32_t(b), 0, 0, 0};
            for (int a = 0; a < 3; ++a)
                k[size_t(3 - a)] = int32_t(std::floor((p[row * 3 + a] - g.point_cloud_range[size_t(a)]) /
                                                      g.voxel_size[size_t(a)])) / s;
            if (seen.insert(k).second) ind.insert(ind.end(), k.begin(), k.end());
        }
    const int64_t M = int64_t(ind.size() / 4);
    const sparse::Int3 shape = {g.sparse_shape()[0] / s + 1, g.sparse_shape()[1] / s, g.sparse_shape()[2] / s};
    return sparse::sparse_tensor(test::randn({M, channels}, seed), Tensor::from_vector<int32_t>(ind, {M, 4}), shape,
                                 int(cnt.size()));
}

PfeConfig small_pfe() {
    PfeConfig c;
    c.num_keypoints = 3;
    c.num_output_features = 5;
    c.features_source = {"bev", "x_conv1", "raw_points"};
    c.sa_layer.x_conv1 = {1, {}, {{3}, {2, 2}}, {0.3, 0.6}, {4, 4}};
    c.sa_layer.raw_points = {1, {}, {{3}, {2}}, {0.4, 0.8}, {4, 6}};
    return c;
}

}  // namespace

TEST(VoxelSetAbstraction, ParameterCountsAndNamesOfThePublishedConfigs) {
    Rng rng(1);
    PfeConfig kitti;  // pv_rcnn.yaml's PFE, LSF points x, y, z (C_raw = 3)
    VoxelSetAbstraction vsa(kitti, kitti_grid(), 256, 3, kConvChannels, rng);
    EXPECT_EQ(vsa.num_parameters(), 123264);
    EXPECT_EQ(vsa.num_point_features_before_fusion(), 640);
    std::map<std::string, Shape> names;
    for (const nn::NamedTensor& t : vsa.state_dict()) names[t.name] = t.tensor.shape();
    EXPECT_EQ(names.at("SA_layers.0.mlps.0.0.weight"), (Shape{16, 19, 1, 1}));  // x_conv1, 16 + 3 -> 16
    EXPECT_EQ(names.at("SA_layers.3.mlps.1.3.weight"), (Shape{64, 64, 1, 1}));  // x_conv4, second radius
    EXPECT_EQ(names.at("SA_rawpoints.mlps.0.0.weight"), (Shape{16, 3, 1, 1}));
    EXPECT_EQ(names.at("SA_rawpoints.mlps.1.4.running_var"), (Shape{16}));
    EXPECT_EQ(names.at("vsa_point_feature_fusion.0.weight"), (Shape{128, 640}));
    EXPECT_EQ(names.count("vsa_point_feature_fusion.1.num_batches_tracked"), 1u);
    EXPECT_EQ(names.size(), 5u * 2 * 2 * 6 + 1 + 5);  // 5 sources x 2 radii x 2 layers x (conv + 5 BN), fusion

    PfeConfig waymo;  // the LSF Waymo sources
    waymo.features_source = {"bev", "x_conv3", "x_conv4", "raw_points"};
    VoxelSetAbstraction vw(waymo, kitti_grid(), 256, 3, kConvChannels, rng);
    EXPECT_EQ(vw.num_parameters(), 105184);
    EXPECT_EQ(vw.num_point_features_before_fusion(), 544);

    PointHeadConfig ph;
    EXPECT_EQ(PointHeadSimple(ph, 1, 640, rng).num_parameters(), 230657);
    EXPECT_EQ(PointHeadSimple(ph, 1, 544, rng).num_parameters(), 206081);
    std::set<std::string> head;
    for (const nn::NamedTensor& t : PointHeadSimple(ph, 1, 640, rng).state_dict()) head.insert(t.name);
    EXPECT_TRUE(head.count("cls_layers.0.weight") && head.count("cls_layers.1.running_mean") &&
                head.count("cls_layers.6.weight") && head.count("cls_layers.6.bias"));
    EXPECT_FALSE(head.count("cls_layers.0.bias"));
}

TEST(VoxelSetAbstraction, ConfigKeysAndErrors) {
    const std::string base = "MODEL:\n  NAME: PVRCNN\n  ROI_HEAD:\n    NAME: PVRCNNHead\n"
                             "  PFE:\n    NAME: VoxelSetAbstraction\n    NUM_KEYPOINTS: 1024\n"
                             "    FEATURES_SOURCE: ['bev', 'x_conv3', 'raw_points']\n    SA_LAYER:\n"
                             "      x_conv3:\n        DOWNSAMPLE_FACTOR: 4\n        INPUT_CHANNELS: 32\n"
                             "        MLPS: [[8], [8, 8]]\n        POOL_RADIUS: [1.2, 2.4]\n        NSAMPLE: [16, 32]\n"
                             "  POINT_HEAD:\n    NAME: PointHeadSimple\n    CLS_FC: [64]\n"
                             "    TARGET_CONFIG:\n      GT_EXTRA_WIDTH: [0.3, 0.2, 0.1]\n";
    ConfigLoadOptions o;
    o.data_dir = std::string(LSF_SOURCE_DIR) + "/data";
    const DetectorConfig c = load_config_string(base, "pv.yaml", o);
    validate_config(c);
    ASSERT_TRUE(c.model.pfe && c.model.point_head);
    EXPECT_EQ(c.model.pfe->num_keypoints, 1024);
    EXPECT_EQ(*c.model.pfe->sa_layer.x_conv3.input_channels, 32);
    EXPECT_EQ(c.model.pfe->sa_layer.x_conv3.mlps, (std::vector<std::vector<int>>{{8}, {8, 8}}));
    EXPECT_FALSE(c.model.pfe->sa_layer.x_conv1.input_channels.has_value());  // OpenPCDet's rule: MLPS[0][0]
    EXPECT_EQ(c.model.point_head->target_config.gt_extra_width, (std::vector<double>{0.3, 0.2, 0.1}));
    EXPECT_EQ(c.model.point_head->loss_config.loss_weights.point_cls_weight, 1.0);

    using test::error_of;
    auto err = [&](const std::string& model) {  // a PVRCNN config with `model` under MODEL
        const std::string text = "MODEL:\n  NAME: PVRCNN\n  ROI_HEAD:\n    NAME: PVRCNNHead\n" + model;
        return error_of([&] { validate_config(load_config_string(text, "pv.yaml", o)); });
    };
    const std::string head = "  POINT_HEAD:\n    NAME: PointHeadSimple\n";
    EXPECT_EQ(err("  PFE:\n    NAME: VoxelSetAbstraction\n" + head), "");
    EXPECT_NE(err("  PFE:\n    SAMPLE_METHOD: SPC\n" + head).find("MODEL.PFE.SAMPLE_METHOD"), std::string::npos);
    EXPECT_NE(err("  PFE:\n    FEATURES_SOURCE: ['bev', 'x_conv5']\n" + head).find("x_conv5"), std::string::npos);
    EXPECT_NE(err("  PFE:\n    SA_LAYER:\n      x_conv2:\n        NSAMPLE: [16]\n" + head).find("SA_LAYER.x_conv2"),
              std::string::npos);
    EXPECT_NE(err("  PFE:\n    SPC_SAMPLING: {}\n" + head).find("unknown key"), std::string::npos);
    EXPECT_NE(err(head).find("PVRCNN needs a PFE"), std::string::npos);
    EXPECT_NE(err("  PFE:\n    NAME: VoxelSetAbstraction\n").find("PVRCNN needs a POINT_HEAD"), std::string::npos);
    const std::string second = error_of([&] {
        validate_config(load_config_string("MODEL:\n  PFE:\n    NUM_KEYPOINTS: 8\n", "pv.yaml", o));
    });
    EXPECT_NE(second.find("only PVRCNN has a PFE"), std::string::npos) << second;

    // The SA input width must match the backbone level it reads.
    Rng rng(1);
    const std::string e = error_of([&] { VoxelSetAbstraction(*c.model.pfe, kitti_grid(), 256, 3, kConvChannels, rng); });
    EXPECT_NE(e.find("SA_LAYER.x_conv3: 32 input channels (INPUT_CHANNELS) but x_conv3 has 64"), std::string::npos) << e;
}

TEST(VoxelSetAbstraction, BevSourceIsExactOnALinearMapAndKeypointsAreFarthestPoints) {
    const sparse::GridInfo g = small_grid();
    PfeConfig c;
    c.num_keypoints = 6;
    c.features_source = {"bev"};
    Rng rng(3);
    VoxelSetAbstraction vsa(c, g, 2, 3, {1, 1, 1, 1}, rng, DType::f64);
    vsa.eval();
    const std::vector<int64_t> cnt = {40, 30};
    StackedPoints pts{uniform_points(70, 5, 5.5f, -3.1f, 3.1f, -0.8f, 0.8f), Tensor(), cnt};
    // map (B, 2, H = 10, W = 8): channel 0 = x pixel + 10 b, channel 1 = 2 y pixel - 1.
    Tensor map = Tensor::empty({2, 2, 10, 8}, DType::f64);
    double* m = map.data<double>();
    for (int b = 0; b < 2; ++b)
        for (int y = 0; y < 10; ++y)
            for (int x = 0; x < 8; ++x) {
                m[((b * 2 + 0) * 10 + y) * 8 + x] = x + 10.0 * b;
                m[((b * 2 + 1) * 10 + y) * 8 + x] = 2.0 * y - 1;
            }
    Backbone3dOutput b3;
    PointFeatures o = vsa.forward(pts, b3, map);
    ASSERT_EQ(o.point_features_before_fusion.shape(), (Shape{12, 2}));
    EXPECT_EQ(o.point_features.shape(), (Shape{12, 128}));
    const float* pc = o.point_coords.data<float>();
    const double* f = o.point_features_before_fusion.data<double>();
    for (int64_t i = 0; i < 12; ++i) {
        EXPECT_EQ(pc[i * 4], float(i / 6));
        const double xp = (double(pc[i * 4 + 1]) - 0) / 0.1 / 8, yp = (double(pc[i * 4 + 2]) + 4) / 0.1 / 8;
        ASSERT_TRUE(xp < 7.0 && yp < 9.0);  // inside the last column and row: no clamping
        EXPECT_NEAR(f[i * 2], xp + 10.0 * double(i / 6), 1e-12) << i;
        EXPECT_NEAR(f[i * 2 + 1], 2 * yp - 1, 1e-12) << i;
    }
    // keypoint 0 of each frame is its first point; keypoint 1 the point farthest from it.
    const float* p = pts.xyz.data<float>();
    for (int b = 0; b < 2; ++b) {
        const int64_t s = b == 0 ? 0 : 40;
        for (int a = 0; a < 3; ++a) EXPECT_EQ(pc[b * 6 * 4 + 1 + a], p[s * 3 + a]);
        double best = -1;
        int64_t far = -1;
        for (int64_t i = s; i < s + cnt[size_t(b)]; ++i) {
            double d = 0;
            for (int a = 0; a < 3; ++a) d += std::pow(double(p[i * 3 + a]) - p[s * 3 + a], 2);
            if (d > best) best = d, far = i;
        }
        for (int a = 0; a < 3; ++a) EXPECT_EQ(pc[(b * 6 + 1) * 4 + 1 + a], p[far * 3 + a]);
    }
}

#ifdef _OPENMP
TEST(VoxelSetAbstraction, KeypointsAreDeterministicAndThreadCountIndependent) {
    PfeConfig c;
    c.num_keypoints = 256;
    Rng rng(3);
    VoxelSetAbstraction vsa(c, kitti_grid(), 256, 3, kConvChannels, rng);
    const Tensor xyz = uniform_points(30000, 9, 70.0f, -40.0f, 40.0f, -3.0f, 1.0f);
    const std::vector<int64_t> cnt = {20000, 10000};
    auto run = [&] { return std::vector<Tensor>{vsa.sample_keypoints(xyz, cnt).to(DType::f32)}; };
    const auto [many, one] = test::on_default_and_one_thread(run);
    EXPECT_EQ(many, one);
    EXPECT_EQ(run()[0].to_vector<float>(), many);
    std::set<float> distinct(many.begin(), many.begin() + 256);
    EXPECT_EQ(distinct.size(), 256u);  // 256 different points of frame 0
}
#endif

TEST(VoxelSetAbstraction, FusionPathFiniteDifferencesOnAFewKeypoints) {
    const sparse::GridInfo g = small_grid();
    Rng rng(4);
    VoxelSetAbstraction vsa(small_pfe(), g, 2, 4, {3, 4, 4, 4}, rng, DType::f64);
    vsa.train();
    const std::vector<int64_t> cnt = {40, 30};
    StackedPoints pts{uniform_points(70, 6, 2.0f, -1.0f, 1.0f, -0.5f, 0.5f), test::randn({70, 1}, 7).to(DType::f32), cnt};
    Backbone3dOutput b3;
    b3.x_conv1 = voxels_of(pts.xyz, cnt, g, 1, 3, 8);
    const Tensor map = test::randn({2, 2, 10, 8}, 9);
    std::map<std::string, Tensor> p;
    for (const nn::NamedTensor& t : vsa.named_parameters()) p[t.name] = t.tensor;
    // inputs: the source features and map, the fusion's weight and BN affine, one SA conv of each source
    std::vector<Tensor> in = {b3.x_conv1.features, map, p.at("vsa_point_feature_fusion.0.weight"),
                              p.at("vsa_point_feature_fusion.1.weight"), p.at("vsa_point_feature_fusion.1.bias"),
                              p.at("SA_layers.0.mlps.1.3.weight"), p.at("SA_rawpoints.mlps.0.0.weight")};
    auto f = [&](const std::vector<Tensor>& v) {
        Backbone3dOutput x = b3;
        x.x_conv1 = b3.x_conv1.replace_feature(v[0]);
        return vsa.forward(pts, x, v[1]).point_features;
    };
    EXPECT_EQ(f(in).shape(), (Shape{6, 5}));
    EXPECT_EQ(vsa.num_point_features_before_fusion(), 2 + 3 + 2 + 3 + 2);
    test::gradcheck("VoxelSetAbstraction", f, in, 1e-6, 1e-5);
}

TEST(PointHeadSimple, TargetsInsideIgnoreBandOutsideAndOtherFrames) {
    PointHeadConfig c;  // GT_EXTRA_WIDTH 0.2: the box grows by 0.1 m on every side
    Rng rng(1);
    PointHeadSimple head(c, 1, 4, rng);
    GtBoxes f0;
    f0.boxes = {0, 0, 0, 2, 1, 1, 0, 10, 0, 0, 2, 2, 2, float(M_PI / 2)};
    f0.labels = {1, 3};
    GtBoxes f1;  // frame 1: no boxes
    const std::vector<float> coords = {
        0, 0.95f, 0, 0,     // inside box 0
        0, 1.05f, 0, 0,     // in the band along x
        0, 1.15f, 0, 0,     // outside the enlarged box
        0, 0, 0.54f, 0.2f,  // band along y (half width 0.5 -> 0.6)
        0, 0, 0, 0.58f,     // band along z (half height 0.5 -> 0.6)
        0, 10.9f, 0.5f, 0,  // inside the rotated box 1
        0, 11.05f, 0, 0,    // its band
        1, 0.95f, 0, 0,     // frame 1 has no box there
    };
    const Tensor pc = Tensor::from_vector<float>(coords, {8, 4});
    EXPECT_EQ(head.assign_targets(pc, {f0, f1}), (std::vector<int32_t>{1, -1, 0, -1, -1, 1, -1, 0}));
    PointHeadSimple per_class(c, 3, 4, rng);  // not class-agnostic: the box's class
    EXPECT_EQ(per_class.assign_targets(pc, {f0, f1}), (std::vector<int32_t>{1, -1, 0, -1, -1, 3, -1, 0}));
}

TEST(PointHeadSimple, FocalLossByHand) {
    PointHeadConfig c;
    c.loss_config.loss_weights.point_cls_weight = 1.5;
    Rng rng(1);
    PointHeadSimple head(c, 1, 4, rng);
    PointHeadOutput o;
    const std::vector<double> x = {0.3, -1.2, 2.0, 0.7, -0.1};
    o.point_cls_preds = Tensor::from_vector<double>(x, {5, 1});
    const std::vector<int32_t> labels = {1, 0, -1, 1, 0};
    double want = 0;
    for (size_t i = 0; i < x.size(); ++i) {
        if (labels[i] < 0) continue;
        const double t = labels[i] > 0, p = 1 / (1 + std::exp(-x[i]));
        const double pt = t * (1 - p) + (1 - t) * p, aw = t * 0.25 + (1 - t) * 0.75;
        const double bce = std::max(x[i], 0.0) - x[i] * t + std::log1p(std::exp(-std::abs(x[i])));
        want += aw * pt * pt * bce / 2;  // two positives
    }
    EXPECT_NEAR(head.loss(o, labels).item(), 1.5 * want, 1e-12);
    // no positive: weights 1 / max(0, 1) = 1
    const std::vector<int32_t> none = {0, 0, 0, -1, -1};
    double bg = 0;
    for (size_t i = 0; i < 3; ++i) {
        const double p = 1 / (1 + std::exp(-x[i]));
        bg += 0.75 * p * p * (std::max(x[i], 0.0) + std::log1p(std::exp(-std::abs(x[i]))));
    }
    EXPECT_NEAR(head.loss(o, none).item(), 1.5 * bg, 1e-12);
}

TEST(PointHeadSimple, LossAndScoresFiniteDifferences) {
    PointHeadConfig c;
    c.cls_fc = {5, 4};
    Rng rng(2);
    PointHeadSimple head(c, 1, 6, rng, DType::f64);
    head.train();
    const std::vector<int32_t> labels = {1, 0, -1, 1, 0, 0, 1};
    std::map<std::string, Tensor> p;
    for (const nn::NamedTensor& t : head.named_parameters()) p[t.name] = t.tensor;
    std::vector<Tensor> in = {test::randn({7, 6}, 3), p.at("cls_layers.0.weight"), p.at("cls_layers.1.weight"),
                              p.at("cls_layers.6.weight"), p.at("cls_layers.6.bias")};
    auto loss = [&](const std::vector<Tensor>& v) { return head.loss(head.forward(v[0]), labels); };
    test::gradcheck("PointHeadSimple loss", loss, in, 1e-6, 1e-5);
    head.zero_grad();  // the second check starts from fresh gradients
    in[0] = test::randn({7, 6}, 4);
    auto scores = [&](const std::vector<Tensor>& v) { return head.forward(v[0]).point_cls_scores; };
    test::gradcheck("PointHeadSimple scores", scores, in, 1e-6, 1e-5);
}
