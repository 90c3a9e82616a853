// Gradient checks and value tests of max/argmax and the shape/indexing ops (concat, slice,
// index_select, scatter_add, gather); the bucketed scatter_add kernel against its serial reference.
#include "lib/kernels/shape.h"
#include "tests/test_util.h"

using namespace lsf;
using test::gradcheck;
using test::randn;
using V = std::vector<Tensor>;

GRADCHECK_TEST(max) {
    // Random normals: ties (and so kinks) have probability zero.
    gradcheck("max", [](const V& v) { return max(v[0], 1); }, {randn({3, 5, 4}, 1)});
    gradcheck("max", [](const V& v) { return max(v[0], -1, true); }, {randn({4, 6}, 2)});
    gradcheck("max", [](const V& v) { return max(v[0], 0); }, {randn({7}, 3)});
}

TEST(Max, ValuesArgmaxAndFirstTie) {
    Tensor x = Tensor::from_vector<float>({1, 5, 5, 2, 0, -1, 3, 3}, {2, 4});
    EXPECT_EQ(max(x, 1).to_vector<float>(), (std::vector<float>{5, 3}));
    EXPECT_EQ(argmax(x, 1).to_vector<int64_t>(), (std::vector<int64_t>{1, 2}));
    EXPECT_EQ(argmax(x, 0).to_vector<int64_t>(), (std::vector<int64_t>{0, 0, 0, 1}));
    EXPECT_EQ(max(x, 0, true).shape(), (Shape{1, 4}));
    // The gradient goes to the first maximum only.
    Tensor xd = x.to(DType::f64).set_requires_grad();
    backward(sum(max(xd, 1)));
    EXPECT_EQ(xd.grad().to_vector<double>(), (std::vector<double>{0, 1, 0, 0, 0, 0, 1, 0}));
    EXPECT_THROW(max(x, 2), Error);
    EXPECT_THROW(max(Tensor::zeros({2, 0}), 1), Error);
}

GRADCHECK_TEST(concat) {
    gradcheck("concat", [](const V& v) { return concat({v[0], v[1], v[2]}, 1); },
              {randn({2, 3, 2}, 1), randn({2, 1, 2}, 2), randn({2, 4, 2}, 3)});
    gradcheck("concat", [](const V& v) { return concat({v[0], v[1]}, -1); }, {randn({3, 2}, 4), randn({3, 5}, 5)});
}

TEST(Concat, ValuesDtypesAndErrors) {
    Tensor a = Tensor::from_vector<int64_t>({1, 2, 3, 4}, {2, 2}), b = Tensor::from_vector<int64_t>({9, 8}, {2, 1});
    EXPECT_EQ(concat({a, b}, 1).to_vector<int64_t>(), (std::vector<int64_t>{1, 2, 9, 3, 4, 8}));
    EXPECT_EQ(concat({a, a}, 0).shape(), (Shape{4, 2}));
    EXPECT_THROW(concat({a, b}, 0), Error);
    EXPECT_THROW(concat({a, a.to(DType::f32)}, 0), Error);
    EXPECT_THROW(concat({}, 0), Error);
}

GRADCHECK_TEST(slice) {
    gradcheck("slice", [](const V& v) { return slice(v[0], 1, 1, 4); }, {randn({2, 5, 3}, 1)});
    gradcheck("slice", [](const V& v) { return slice(v[0], -1, -2, 3); }, {randn({4, 3}, 2)});
}

TEST(Slice, ValuesAndErrors) {
    Tensor x = Tensor::from_vector<float>({0, 1, 2, 3, 4, 5}, {2, 3});
    EXPECT_EQ(slice(x, 1, 1, 3).to_vector<float>(), (std::vector<float>{1, 2, 4, 5}));
    EXPECT_EQ(slice(x, 0, 1, 2).to_vector<float>(), (std::vector<float>{3, 4, 5}));
    EXPECT_EQ(slice(x, 1, 2, 2).numel(), 0);
    EXPECT_THROW(slice(x, 1, 2, 4), Error);
    EXPECT_THROW(slice(x, 1, 2, 1), Error);
}

GRADCHECK_TEST(index_select) {
    Tensor idx = Tensor::from_vector<int64_t>({2, 0, 2, 3}, {4});  // repeats accumulate in backward
    gradcheck("index_select", [idx](const V& v) { return index_select(v[0], 1, idx); }, {randn({2, 4, 3}, 1)});
    gradcheck("index_select", [idx](const V& v) { return index_select(v[0], 0, idx); }, {randn({5, 2}, 2)});
}

TEST(IndexSelect, ValuesI32AndErrors) {
    Tensor x = Tensor::from_vector<float>({0, 1, 2, 3, 4, 5}, {3, 2});
    Tensor i32 = Tensor::from_vector<int32_t>({2, 2, 0}, {3});
    EXPECT_EQ(index_select(x, 0, i32).to_vector<float>(), (std::vector<float>{4, 5, 4, 5, 0, 1}));
    EXPECT_THROW(index_select(x, 0, Tensor::from_vector<int64_t>({3}, {1})), Error);
    EXPECT_THROW(index_select(x, 0, Tensor::from_vector<int64_t>({-1}, {1})), Error);
    EXPECT_THROW(index_select(x, 0, Tensor::from_vector<float>({0}, {1})), Error);
}

GRADCHECK_TEST(scatter_add) {
    Tensor idx = Tensor::from_vector<int64_t>({1, 3, 1, 0, 3}, {5});
    gradcheck("scatter_add", [idx](const V& v) { return scatter_add(v[0], 0, idx, 4); }, {randn({5, 3}, 1)});
    gradcheck("scatter_add", [idx](const V& v) { return scatter_add(v[0], 1, idx, 6); }, {randn({2, 5, 2}, 2)});
}

TEST(ScatterAdd, ValuesAndBucketsMatchReference) {
    Tensor src = Tensor::from_vector<float>({1, 2, 3, 4}, {4, 1});
    Tensor idx = Tensor::from_vector<int64_t>({2, 0, 2, 2}, {4});
    EXPECT_EQ(scatter_add(src, 0, idx, 3).to_vector<float>(), (std::vector<float>{2, 0, 8}));
    EXPECT_THROW(scatter_add(src, 0, idx, 2), Error);
    EXPECT_THROW(scatter_add(src, 0, Tensor::from_vector<int64_t>({0}, {1}), 3), Error);
    // Large random case through the parallel bucket kernel vs the serial reference, bit-exact
    // (each destination sums its sources in increasing order in both).
    const int64_t outer = 3, K = 5000, D = 700, inner = 17;
    std::mt19937_64 rng(7);
    std::vector<int64_t> index(K);
    for (auto& v : index) v = int64_t(rng() % D);
    Tensor s = randn({outer, K, inner}, 8, DType::f32);
    Tensor fast = scatter_add(s, 1, Tensor::from_vector<int64_t>(index, {K}), D);
    Tensor ref = Tensor::empty({outer, D, inner});
    kernels::scatter_add_ref(s.data<float>(), index.data(), ref.data<float>(), outer, K, D, inner);
    EXPECT_EQ(fast.to_vector<float>(), ref.to_vector<float>());
    // An empty source gives zeros.
    Tensor z = scatter_add(Tensor::zeros({0, 2}), 0, Tensor::zeros({0}, DType::i64), 3);
    EXPECT_EQ(z.to_vector<float>(), std::vector<float>(6, 0.f));
}

GRADCHECK_TEST(gather) {
    Tensor idx = Tensor::from_vector<int64_t>({0, 2, 2, 1, 1, 0, 3, 3, 2, 0, 1, 1}, {2, 3, 2});
    gradcheck("gather", [idx](const V& v) { return gather(v[0], 1, idx); }, {randn({2, 4, 2}, 1)});
    Tensor i2 = Tensor::from_vector<int64_t>({2, 0, 1, 1, 0, 2}, {3, 2});
    gradcheck("gather", [i2](const V& v) { return gather(v[0], 0, i2); }, {randn({3, 2}, 2)});
}

TEST(Gather, ValuesAndErrors) {
    // torch.gather(x, 1, idx): out[i][j] = x[i][idx[i][j]]
    Tensor x = Tensor::from_vector<float>({1, 2, 3, 4, 5, 6}, {2, 3});
    Tensor idx = Tensor::from_vector<int64_t>({2, 0, 1, 1}, {2, 2});
    EXPECT_EQ(gather(x, 1, idx).to_vector<float>(), (std::vector<float>{3, 1, 5, 5}));
    EXPECT_THROW(gather(x, 1, Tensor::from_vector<int64_t>({0, 0}, {1, 2})), Error);  // sizes differ off the axis
    Tensor idx3 = Tensor::from_vector<int64_t>({2, 0, 0, 1, 1, 2}, {2, 3});
    EXPECT_EQ(gather(x, 1, idx3).to_vector<float>(), (std::vector<float>{3, 1, 1, 5, 5, 6}));
    Tensor idx1 = Tensor::from_vector<int64_t>({2, 0, 1}, {1, 3});
    EXPECT_THROW(gather(x, 0, idx1), Error);  // row index 2 out of range for 2 rows
    Tensor ok = Tensor::from_vector<int64_t>({1, 0, 1}, {1, 3});
    EXPECT_EQ(gather(x, 0, ok).to_vector<float>(), (std::vector<float>{4, 2, 6}));
}
