// The differentiable sparse ops on SparseTensor: float64 central-difference gradient checks,
// a VoxelBackBone8x-shaped chain with map reuse, determinism across thread counts, edge cases
// (zero voxels, one voxel, grid corners, duplicate and out-of-range coordinates), densification.
#include <gtest/gtest.h>
#include <omp.h>

#include "lib/sparse/conv_kernels.h"
#include "lib/sparse/sparse_tensor.h"
#include "tests/sparse/dense_reference.h"
#include "tests/test_util.h"

namespace lsf::sparse {
namespace {
using lsf::test::error_of;
using lsf::test::gradcheck;
using lsf::test::randn;
using V = std::vector<Tensor>;

Tensor coords_of(const testing::SparseInput& si) {
    Tensor t = Tensor::empty({si.n, 4}, DType::i32);
    std::copy(si.coords.begin(), si.coords.end(), t.data<int32_t>());
    return t;
}

struct Small {
    testing::SparseInput si = testing::random_sites({2, 5, 6, 5}, 0.12, 21);
    Tensor idx = coords_of(si);
    Int3 shape{5, 6, 5};
};

GRADCHECK_TEST(subm_conv3d) {
    Small s;
    gradcheck("subm_conv3d", [&](const V& v) {
        SparseTensor x = sparse_tensor(v[0], s.idx, s.shape, 2);
        return subm_conv3d(x, v[1], v[2], {3, 3, 3}, "subm1").features;
    }, {randn({s.si.n, 2}, 1), randn({27, 2, 3}, 2), randn({3}, 3)});
}

GRADCHECK_TEST(sparse_conv3d) {
    Small s;
    const ConvGeometry g{{3, 3, 3}, {2, 2, 2}, {1, 1, 1}};
    gradcheck("sparse_conv3d", [&](const V& v) {
        SparseTensor x = sparse_tensor(v[0], s.idx, s.shape, 2);
        return sparse_conv3d(x, v[1], v[2], g, "sp2").features;
    }, {randn({s.si.n, 3}, 4), randn({27, 3, 2}, 5), randn({2}, 6)});
}

GRADCHECK_TEST(sparse_inverse_conv3d) {
    Small s;
    gradcheck("sparse_inverse_conv3d", [&](const V& v) {
        SparseTensor x = sparse_tensor(v[0], s.idx, s.shape, 2);
        SparseTensor y = sparse_conv3d(x, v[1], Tensor(), {{3, 1, 1}, {2, 1, 1}, {0, 0, 0}}, "down");
        return sparse_inverse_conv3d(y, v[2], v[3], "down").features;
    }, {randn({s.si.n, 2}, 7), randn({3, 2, 3}, 8), randn({3, 3, 2}, 9), randn({2}, 10)});
}

// height_compression = sparse_to_dense, then a reshape.
GRADCHECK_TEST(sparse_to_dense) {
    Small s;
    gradcheck("height_compression", [&](const V& v) {
        return height_compression(sparse_tensor(v[0], s.idx, s.shape, 2));
    }, {randn({s.si.n, 3}, 11)});
}

TEST(SparseOps, HeightCompressionLayout) {
    // One voxel at (b=1, z=2, y=3, x=4) with features (10, 20): BEV channel c*D + z.
    Tensor f = Tensor::from_vector<float>({10.f, 20.f}, {1, 2});
    Tensor idx = Tensor::from_vector<int32_t>({1, 2, 3, 4}, {1, 4});
    Tensor bev = height_compression(sparse_tensor(f, idx, {3, 5, 6}, 2));
    ASSERT_EQ(bev.shape(), (Shape{2, 6, 5, 6}));
    const float* p = bev.data<float>();
    double total = 0;
    for (int64_t i = 0; i < bev.numel(); ++i) total += p[i];
    EXPECT_EQ(total, 30.0);
    EXPECT_EQ(p[((1 * 6 + 0 * 3 + 2) * 5 + 3) * 6 + 4], 10.f);
    EXPECT_EQ(p[((1 * 6 + 1 * 3 + 2) * 5 + 3) * 6 + 4], 20.f);
}

// A VoxelBackBone8x-shaped chain: the SubM map of a level is built once and reused.
TEST(SparseOps, ChainReusesMapsAndBackpropagates) {
    testing::SparseInput si = testing::random_sites({1, 9, 16, 16}, 0.08, 5);
    Tensor f = randn({si.n, 4}, 1, DType::f32).set_requires_grad(true);
    Tensor w1 = randn({27, 4, 16}, 2, DType::f32, 0.2).set_requires_grad(true);
    Tensor w2 = randn({27, 16, 16}, 3, DType::f32, 0.1).set_requires_grad(true);
    Tensor w3 = randn({27, 16, 32}, 4, DType::f32, 0.1).set_requires_grad(true);
    Tensor w4 = randn({3, 32, 8}, 5, DType::f32, 0.1).set_requires_grad(true);
    Tensor gamma = Tensor::ones({16}), beta = Tensor::zeros({16}), rm = Tensor::zeros({16}), rv = Tensor::ones({16});
    SparseTensor x = sparse_tensor(f, coords_of(si), {9, 16, 16}, 1);
    x = subm_conv3d(x, w1, Tensor(), {3, 3, 3}, "subm1");
    const KernelMap* first = x.cache->entries.at("subm1").map.get();
    x = sparse_batch_norm_relu(x, gamma, beta, rm, rv, true);
    x = subm_conv3d(x, w2, Tensor(), {3, 3, 3}, "subm1");
    EXPECT_EQ(x.cache->entries.at("subm1").map.get(), first);
    x = sparse_conv3d(x, w3, Tensor(), {{3, 3, 3}, {2, 2, 2}, {1, 1, 1}}, "spconv2");
    EXPECT_EQ(x.spatial_shape, (Int3{5, 8, 8}));
    x = sparse_conv3d(x, w4, Tensor(), {{3, 1, 1}, {2, 1, 1}, {0, 0, 0}}, "spconv_down2");
    EXPECT_EQ(x.spatial_shape, (Int3{2, 8, 8}));
    EXPECT_EQ(x.cache->entries.size(), 3u);
    Tensor bev = height_compression(x);
    ASSERT_EQ(bev.shape(), (Shape{1, 16, 8, 8}));
    backward(sum(mul(bev, bev)));
    for (Tensor* t : {&f, &w1, &w2, &w3, &w4}) {
        ASSERT_TRUE(t->grad().defined());
        double s = 0;
        for (float g : t->grad().to_vector<float>()) s += std::abs(g);
        EXPECT_GT(s, 0.0);
        EXPECT_TRUE(std::isfinite(s));
    }
    EXPECT_THROW(subm_conv3d(x, randn({27, 8, 8}, 6, DType::f32), Tensor(), {3, 3, 3}, "subm1"), Error);
}

TEST(SparseOps, SameResultForOneAndTwoThreads) {
    testing::SparseInput si = testing::random_sites({2, 15, 40, 40}, 0.1, 9);
    const GridShape gs = si.shape;
    std::vector<float> x = testing::random_values<float>(size_t(si.n) * 32, 1),
                       w = testing::random_values<float>(size_t(27) * 32 * 64, 2);
    auto run = [&](int threads, std::vector<float>* y, std::vector<float>* dx, std::vector<float>* dw,
                   std::vector<int32_t>* oc) {
        omp_set_num_threads(threads);
        KernelMap ms = kernel_map_subm(si.coords.data(), si.n, gs, {3, 3, 3});
        KernelMap mc = kernel_map_conv(si.coords.data(), si.n, gs, {{3, 3, 3}, {2, 2, 2}, {1, 1, 1}}, oc);
        for (const KernelMap* m : {&ms, &mc}) {
            PairView v = pair_view(*m);
            std::vector<float> yy(size_t(v.n_out) * 64), gx(x.size()), gw(w.size());
            sconv_forward(x.data(), 32, w.data(), 64, v, yy.data());
            sconv_backward_input(yy.data(), 64, w.data(), 32, v, gx.data());
            sconv_backward_weight(x.data(), 32, yy.data(), 64, v, gw.data());
            y->insert(y->end(), yy.begin(), yy.end());
            dx->insert(dx->end(), gx.begin(), gx.end());
            dw->insert(dw->end(), gw.begin(), gw.end());
            y->insert(y->end(), m->in.begin(), m->in.end());  // maps identical too
            y->insert(y->end(), m->out.begin(), m->out.end());
        }
    };
    const int saved = omp_get_max_threads();
    std::vector<float> y1, dx1, dw1, y2, dx2, dw2;
    std::vector<int32_t> o1, o2;
    run(1, &y1, &dx1, &dw1, &o1);
    run(2, &y2, &dx2, &dw2, &o2);
    omp_set_num_threads(saved);
    EXPECT_EQ(o1, o2);
    EXPECT_TRUE(y1 == y2) << "forward differs between 1 and 2 threads";
    EXPECT_TRUE(dx1 == dx2) << "input gradient differs between 1 and 2 threads";
    EXPECT_TRUE(dw1 == dw2) << "weight gradient differs between 1 and 2 threads";
}

TEST(SparseOpsEdge, ZeroVoxels) {
    Tensor f = Tensor::zeros({0, 4});
    f.set_requires_grad(true);
    Tensor w = randn({27, 4, 8}, 1, DType::f32).set_requires_grad(true);
    SparseTensor x = sparse_tensor(f, Tensor::empty({0, 4}, DType::i32), {5, 6, 7}, 1);
    SparseTensor y = subm_conv3d(x, w, Tensor(), {3, 3, 3}, "a");
    SparseTensor z = sparse_conv3d(y, randn({27, 8, 8}, 2, DType::f32), Tensor(), {{3, 3, 3}, {2, 2, 2}, {1, 1, 1}}, "b");
    EXPECT_EQ(y.num_active(), 0);
    EXPECT_EQ(z.num_active(), 0);
    Tensor bev = height_compression(z);
    EXPECT_EQ(bev.shape(), (Shape{1, 8 * 3, 3, 4}));
    backward(sum(bev));
    ASSERT_TRUE(w.grad().defined());
    for (float g : w.grad().to_vector<float>()) EXPECT_EQ(g, 0.f);
}

TEST(SparseOpsEdge, OneVoxelAndCorners) {
    // One voxel: SubM output = x . W[centre]; at a corner, a strided conv reaches exactly the
    // outputs whose receptive field contains it (checked against the dense oracle).
    Tensor f = Tensor::from_vector<double>({1.0, -2.0}, {1, 2});
    Tensor w = randn({27, 2, 3}, 3);
    SparseTensor x = sparse_tensor(f, Tensor::from_vector<int32_t>({0, 2, 3, 1}, {1, 4}), {5, 5, 5}, 1);
    Tensor y = subm_conv3d(x, w, Tensor(), {3, 3, 3}, "s").features;
    for (int c = 0; c < 3; ++c)
        EXPECT_DOUBLE_EQ(y.data<double>()[c], 1.0 * w.data<double>()[13 * 6 + c] - 2.0 * w.data<double>()[13 * 6 + 3 + c]);
    // Every corner of an odd grid, dense check of a strided conv.
    std::vector<int32_t> corners;
    for (int z : {0, 6}) for (int yy : {0, 8}) for (int xx : {0, 4}) corners.insert(corners.end(), {0, z, yy, xx});
    const GridShape gs{1, 7, 9, 5};
    const ConvGeometry g{{3, 3, 3}, {2, 2, 2}, {1, 1, 1}};
    std::vector<int32_t> oc;
    KernelMap m = kernel_map_conv(corners.data(), 8, gs, g, &oc);
    const GridShape os = conv_output_shape(gs, g);
    auto xv = testing::random_values<double>(8 * 2, 4), wv = testing::random_values<double>(27 * 2 * 3, 5);
    std::vector<double> ys(size_t(m.n_out) * 3);
    sconv_forward_ref(xv.data(), 2, wv.data(), 3, pair_view(m), ys.data());
    auto yd = testing::dense_conv(testing::densify(xv, corners, 2, gs), gs, 2, wv, 3, g, os);
    int64_t nonzero_sites = 0;
    for (int64_t s = 0; s < int64_t(yd.size() / 3); ++s) nonzero_sites += yd[size_t(3 * s)] != 0.0;
    EXPECT_EQ(nonzero_sites, m.n_out);
    for (int64_t i = 0; i < m.n_out; ++i)
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(ys[size_t(3 * i + c)], yd[size_t(testing::dense_index(os, &oc[size_t(4 * i)])) * 3 + c], 1e-12);
}

TEST(SparseOpsEdge, DuplicateAndOutOfRangeCoordinatesAreErrors) {
    Tensor f = Tensor::zeros({3, 2});
    Tensor dup = Tensor::from_vector<int32_t>({0, 1, 1, 1, 0, 2, 2, 2, 0, 1, 1, 1}, {3, 4});
    std::string e = error_of([&] { sparse_tensor(f, dup, {4, 4, 4}, 1); });
    EXPECT_NE(e.find("row 2"), std::string::npos) << e;
    EXPECT_NE(e.find("duplicates"), std::string::npos) << e;
    Tensor out = Tensor::from_vector<int32_t>({0, 1, 1, 1, 0, 0, 4, 0, 0, 2, 2, 2}, {3, 4});
    e = error_of([&] { sparse_tensor(f, out, {4, 4, 4}, 1); });
    EXPECT_NE(e.find("row 1"), std::string::npos) << e;
    EXPECT_NE(e.find("outside"), std::string::npos) << e;
    Tensor bad_batch = Tensor::from_vector<int32_t>({1, 0, 0, 0}, {1, 4});
    EXPECT_THROW(sparse_tensor(Tensor::zeros({1, 2}), bad_batch, {4, 4, 4}, 1), Error);
    Tensor neg = Tensor::from_vector<int32_t>({0, -1, 0, 0}, {1, 4});
    EXPECT_THROW(sparse_tensor(Tensor::zeros({1, 2}), neg, {4, 4, 4}, 1), Error);
    // The kernel-map builders check on their own too.
    std::vector<int32_t> c = {0, 1, 1, 1, 0, 1, 1, 1};
    EXPECT_THROW(kernel_map_subm(c.data(), 2, {1, 4, 4, 4}, {3, 3, 3}), Error);
    EXPECT_THROW(kernel_map_subm_hash(c.data(), 2, {1, 4, 4, 4}, {3, 3, 3}), Error);
    std::vector<int32_t> o = {0, 0, 0, 9};
    std::vector<int32_t> oc;
    EXPECT_THROW(kernel_map_conv(o.data(), 1, {1, 4, 4, 4}, {{3, 3, 3}, {2, 2, 2}, {1, 1, 1}}, &oc), Error);
    // Shape mismatches.
    SparseTensor x = sparse_tensor(Tensor::zeros({1, 2}), Tensor::from_vector<int32_t>({0, 0, 0, 0}, {1, 4}), {4, 4, 4}, 1);
    EXPECT_THROW(subm_conv3d(x, Tensor::zeros({27, 3, 4}), Tensor(), {3, 3, 3}, "k"), Error);
    EXPECT_THROW(sparse_inverse_conv3d(x, Tensor::zeros({27, 2, 4}), Tensor(), "never-built"), Error);
}

}  // namespace
}  // namespace lsf::sparse
