// Voxelisation + MeanVFE against hand-computed cases (range crop, first-come caps, kept points,
// KITTI grid size, GridInfo), a real KITTI frame when present, and the BN+ReLU feature kernels against
// the core batch_norm_relu op (itself gradient-checked in tests/core).
#include <gtest/gtest.h>

#include <fstream>
#include <set>

#include "lib/ops/ops.h"
#include "lib/sparse/feature_kernels.h"
#include "lib/sparse/voxelize.h"
#include "tests/test_util.h"

namespace lsf::sparse {
namespace {

VoxelConfig unit_config() {
    VoxelConfig c;
    c.grid = make_grid_info({0, 0, 0, 4, 4, 2}, {1, 1, 1}, 1);
    c.max_points_per_voxel = 2;
    c.max_voxels_train = 2;
    c.max_voxels_test = 10;
    return c;
}

// OpenPCDet's kitti_dataset.yaml voxeliser with SECOND's BEV stride 8.
VoxelConfig kitti_config() {
    VoxelConfig c;
    c.grid = make_grid_info({0, -40, -3, 70.4, 40, 1}, {0.05, 0.05, 0.1}, 8);
    c.max_points_per_voxel = 5;
    c.max_voxels_train = 16000;
    c.max_voxels_test = 40000;
    return c;
}

TEST(GridInfo, KittiGridAndBevMap) {
    const GridInfo g = kitti_config().grid;
    EXPECT_EQ(g.grid_size, (std::array<int32_t, 3>{1408, 1600, 40}));
    EXPECT_EQ(g.bev_size, (std::array<int32_t, 2>{176, 200}));  // OpenPCDet's feature map: grid // 8
    EXPECT_EQ(g.sparse_shape(), (Int3{41, 1600, 1408}));
    EXPECT_DOUBLE_EQ(g.bev_pixel_x(), 0.4);
    EXPECT_DOUBLE_EQ(g.bev_pixel_y(), 0.4);
    // Waymo (da_waymo_general.yaml): 150.4 m / 0.1, 6 m / 0.15.
    const GridInfo w = make_grid_info({-75.2, -75.2, -2, 75.2, 75.2, 4}, {0.1, 0.1, 0.15}, 8);
    EXPECT_EQ(w.grid_size, (std::array<int32_t, 3>{1504, 1504, 40}));
    EXPECT_EQ(w.bev_size, (std::array<int32_t, 2>{188, 188}));
    // A voxel that does not divide the range is rounded (round, as OpenPCDet); the floor of the map.
    const GridInfo r = make_grid_info({0, 0, 0, 10, 10, 1}, {0.3, 0.4, 0.1}, 4);
    EXPECT_EQ(r.grid_size, (std::array<int32_t, 3>{33, 25, 10}));
    EXPECT_EQ(r.bev_size, (std::array<int32_t, 2>{8, 6}));
    const std::array<double, 3> q = grid_cells_exact({0, 0, 0, 10, 10, 1}, {0.3, 0.4, 0.1});
    EXPECT_NEAR(q[0], 33.3333333, 1e-6);
}

TEST(GridInfo, BadGridIsAnError) {
    EXPECT_NE(test::error_of([] { make_grid_info({0, 0, 0, 4, 4, 2}, {1, 0, 1}, 1); }).find("VOXEL_SIZE[1]"),
              std::string::npos);
    EXPECT_NE(test::error_of([] { make_grid_info({0, 0, 3, 4, 4, 2}, {1, 1, 1}, 1); }).find("axis 2 is empty"),
              std::string::npos);
    EXPECT_NE(test::error_of([] { make_grid_info({0, 0, 0, 4, 4, 2}, {1e-9, 1, 1}, 1); }).find("axis x"),
              std::string::npos);  // 4e9 voxels: not an int32
    EXPECT_THROW(make_grid_info({0, 0, 0, 4, 4, 2}, {1, 1, 1}, 0), Error);
}

TEST(Voxelize, HandComputed) {
    // x y z intensity; voxel (z, y, x)
    const std::vector<float> pts = {
        0.5f, 0.5f, 0.5f, 1.f,   // voxel A (0,0,0)
        3.2f, 1.1f, 1.9f, 2.f,   // voxel B (1,1,3)
        0.1f, 0.9f, 0.2f, 3.f,   // A
        0.7f, 0.3f, 0.4f, 4.f,   // A: third point, dropped (max 2 per voxel)
        4.0f, 1.0f, 1.0f, 5.f,   // x == max: outside
        1.0f, 1.0f, -0.1f, 6.f,  // z below range: dropped
        2.5f, 3.5f, 0.5f, 7.f,   // voxel C (0,3,2)
    };
    Voxels v = voxelize(pts.data(), 7, 4, unit_config(), false);
    ASSERT_EQ(v.num_voxels, 3);
    EXPECT_EQ(v.coords, (std::vector<int32_t>{0, 0, 0, 1, 1, 3, 0, 3, 2}));
    EXPECT_EQ(v.num_points, (std::vector<int32_t>{2, 1, 1}));
    std::vector<float> f(size_t(v.num_voxels) * 4);
    mean_vfe(v, f.data());
    const std::vector<float> expect = {0.3f, 0.7f, 0.35f, 2.f, 3.2f, 1.1f, 1.9f, 2.f, 2.5f, 3.5f, 0.5f, 7.f};
    for (size_t i = 0; i < f.size(); ++i) EXPECT_FLOAT_EQ(f[i], expect[i]) << i;
    // Training cap 2: voxel C (third created) is dropped, the others are unchanged.
    Voxels t = voxelize(pts.data(), 7, 4, unit_config(), true);
    EXPECT_EQ(t.num_voxels, 2);
    EXPECT_EQ(t.coords, (std::vector<int32_t>{0, 0, 0, 1, 1, 3}));
    EXPECT_EQ(t.num_points, (std::vector<int32_t>{2, 1}));
    // Batching prepends the frame index.
    std::vector<float> bf;
    std::vector<int32_t> bc;
    batch_voxels({&t, &v}, &bf, &bc);
    EXPECT_EQ(bc.size(), size_t(5 * 4));
    EXPECT_EQ(bc[8], 1);
    EXPECT_EQ(bf.size(), size_t(5 * 4));
}

TEST(Voxelize, BadInputIsAnError) {
    std::vector<float> p = {0.f, 0.f};
    EXPECT_THROW(voxelize(p.data(), 1, 2, unit_config(), false), Error);
    VoxelConfig c = unit_config();
    c.grid = GridInfo{};  // no grid
    EXPECT_THROW(voxelize(p.data(), 0, 3, c, false), Error);
}

TEST(Voxelize, RealKittiFrame) {
    const std::string path = std::string(LSF_REAL_DATA_DIR) + "/kitti_openpcdet_pr653/training/velodyne/000000.bin";
    std::ifstream f(path, std::ios::binary | std::ios::ate);
    if (!f.good()) GTEST_SKIP() << "real data not found at " << path;
    const int64_t n = int64_t(f.tellg()) / 16;
    std::vector<float> pts(size_t(n) * 4);
    f.seekg(0);
    f.read(reinterpret_cast<char*>(pts.data()), n * 16);
    const VoxelConfig c = kitti_config();
    Voxels tr = voxelize(pts.data(), n, 4, c, true), te = voxelize(pts.data(), n, 4, c, false);
    EXPECT_EQ(tr.num_voxels, 16000);  // a full scan fills the training cap
    EXPECT_GT(te.num_voxels, 16000);
    EXPECT_LE(te.num_voxels, 40000);
    std::set<std::array<int32_t, 3>> seen;
    for (int64_t m = 0; m < te.num_voxels; ++m) {
        const int32_t* q = &te.coords[size_t(3 * m)];
        ASSERT_TRUE(q[0] >= 0 && q[0] < 40 && q[1] >= 0 && q[1] < 1600 && q[2] >= 0 && q[2] < 1408);
        ASSERT_TRUE(seen.insert({q[0], q[1], q[2]}).second);
        ASSERT_GE(te.num_points[size_t(m)], 1);
        ASSERT_LE(te.num_points[size_t(m)], 5);
    }
    // First-come: the training voxels are the first 16000 test voxels.
    for (int64_t m = 0; m < tr.num_voxels * 3; ++m) ASSERT_EQ(tr.coords[size_t(m)], te.coords[size_t(m)]);
}

TEST(FeatureKernels, BnReluMatchesCoreOp) {
    for (bool training : {true, false}) {
        Tensor x = test::randn({700, 5}, 1), gamma = test::randn({5}, 2), beta = test::randn({5}, 3);
        Tensor rm = test::randn({5}, 4), rv = add_scalar(abs(test::randn({5}, 5)), 0.5);
        Tensor rm2 = rm.clone(), rv2 = rv.clone();
        x.set_requires_grad(true);
        gamma.set_requires_grad(true);
        beta.set_requires_grad(true);
        Tensor y = batch_norm_relu(x, gamma, beta, rm, rv, training, 0.01, 1e-3);
        Tensor dy = test::randn({700, 5}, 6);
        backward(sum(mul(y, dy)));
        std::vector<double> yo(3500), dx(3500), dg(5), db(5), mean(5), invstd(5);
        bn_relu_forward(x.data<double>(), 700, 5, gamma.data<double>(), beta.data<double>(), rm2.data<double>(),
                        rv2.data<double>(), training, 0.01, 1e-3, mean.data(), invstd.data(), yo.data());
        bn_relu_backward(x.data<double>(), yo.data(), dy.data<double>(), 700, 5, gamma.data<double>(), mean.data(),
                         invstd.data(), training, dx.data(), dg.data(), db.data());
        EXPECT_TENSOR_NEAR(Tensor::from_vector(yo, {700, 5}), y, 1e-12);
        EXPECT_TENSOR_NEAR(Tensor::from_vector(dx, {700, 5}), x.grad(), 1e-10);
        EXPECT_TENSOR_NEAR(Tensor::from_vector(dg, {5}), gamma.grad(), 1e-10);
        EXPECT_TENSOR_NEAR(Tensor::from_vector(db, {5}), beta.grad(), 1e-10);
        EXPECT_TENSOR_NEAR(rm2, rm, 1e-12);
        EXPECT_TENSOR_NEAR(rv2, rv, 1e-12);
    }
}

}  // namespace
}  // namespace lsf::sparse
