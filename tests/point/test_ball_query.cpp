// Ball query: OpenPCDet's semantics on hand cases (strict d2 < r2 at the radius, first hits in
// storage order, padding with the first hit, empty balls) and the grid path identical to the
// brute-force reference at 1 and 2 threads on stacked frames with dense clusters, far centres and
// points exactly on the radius.
#include "lib/point/ball_query.h"
#include "lib/core/rng.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::point;

namespace {

Tensor cloud(const std::vector<float>& v) { return Tensor::from_vector<float>(v, {int64_t(v.size() / 3), 3}); }

// Clusters (many hits: the nsample cap matters), a uniform background and some lattice points at
// exact distances 0.5 / 1.0 from lattice centres.
Tensor scene(int64_t n, uint64_t seed) {
    Rng rng(seed);
    std::vector<float> v;
    for (int64_t i = 0; i < n; ++i) {
        const int kind = int(rng.integer(0, 2));
        if (kind == 0) {
            const double cx = double(rng.integer(-3, 3)) * 4;
            for (int a = 0; a < 3; ++a) v.push_back(float(cx + rng.normal(0, 0.3)));
        } else if (kind == 1) {
            for (int a = 0; a < 3; ++a) v.push_back(float(rng.uniform(-15, 15)));
        } else {
            for (int a = 0; a < 3; ++a) v.push_back(float(rng.integer(-20, 20)) * 0.5f);
        }
    }
    return cloud(v);
}

void expect_same(const BallQueryResult& a, const BallQueryResult& b, const char* what) {
    EXPECT_EQ(a.idx.to_vector<int32_t>(), b.idx.to_vector<int32_t>()) << what;
    EXPECT_EQ(a.empty.to_vector<uint8_t>(), b.empty.to_vector<uint8_t>()) << what;
}

BallQueryResult run_fast(const Tensor& xyz, const std::vector<int64_t>& xc, const Tensor& c,
                         const std::vector<int64_t>& cc, float r, int64_t ns, int threads) {
#ifdef _OPENMP
    const int prev = omp_get_max_threads();
    omp_set_num_threads(threads);
#endif
    BallQueryResult q = ball_query(xyz, xc, c, cc, r, ns);
#ifdef _OPENMP
    omp_set_num_threads(prev);
#endif
    return q;
}

}  // namespace

TEST(BallQuery, HandCaseStrictRadiusOrderPaddingAndEmpty) {
    // Points at distance 0.5 (exactly the radius: excluded, d2 < r2 is strict), 0.25, 0.4, and far.
    Tensor xyz = cloud({0.5f, 0, 0, 0, 0.25f, 0, 9, 9, 9, 0, 0, -0.4f, 0, 0.4999999f, 0});
    Tensor c = cloud({0, 0, 0, 5, 5, 5});
    for (int pass = 0; pass < 2; ++pass) {
        BallQueryResult q = pass ? ball_query(xyz, {5}, c, {2}, 0.5f, 4) : ball_query_reference(xyz, {5}, c, {2}, 0.5f, 4);
        EXPECT_EQ(q.idx.to_vector<int32_t>(), (std::vector<int32_t>{1, 3, 4, 1, 0, 0, 0, 0})) << pass;
        EXPECT_EQ(q.empty.to_vector<uint8_t>(), (std::vector<uint8_t>{0, 1})) << pass;
        // nsample 2: the first two hits in storage order, not the nearest two.
        BallQueryResult q2 = pass ? ball_query(xyz, {5}, c, {2}, 0.5f, 2) : ball_query_reference(xyz, {5}, c, {2}, 0.5f, 2);
        EXPECT_EQ(q2.idx.to_vector<int32_t>(), (std::vector<int32_t>{1, 3, 0, 0})) << pass;
    }
    // The global index: frame offset added, -1 for the empty ball.
    BallQueryResult q = ball_query(xyz, {5}, c, {2}, 0.5f, 4);
    EXPECT_EQ(ball_query_global_index(q, {5}, {2}).to_vector<int64_t>(),
              (std::vector<int64_t>{1, 3, 4, 1, -1, -1, -1, -1}));
}

TEST(BallQuery, GridEqualsBruteForceAtOneAndTwoThreads) {
    // Three frames; centres from the points themselves, from the lattice (exact distances) and far away.
    const std::vector<int64_t> xc = {4000, 2500, 10};
    Tensor xyz = concat({scene(4000, 1), scene(2500, 2), scene(10, 3)}, 0);
    Rng rng(4);
    std::vector<float> cv;
    std::vector<int64_t> cc = {300, 200, 20};
    for (int64_t b = 0, start = 0; b < 3; start += xc[size_t(b)], ++b)
        for (int64_t m = 0; m < cc[size_t(b)]; ++m) {
            const int kind = int(m % 3);
            for (int a = 0; a < 3; ++a) {
                if (kind == 0) cv.push_back(xyz.data<float>()[(start + rng.integer(0, xc[size_t(b)] - 1)) * 3 + a]);
                else if (kind == 1) cv.push_back(float(rng.integer(-20, 20)) * 0.5f);
                else cv.push_back(float(rng.uniform(-40, 40)));
            }
        }
    Tensor c = cloud(cv);
    int empties = 0;
    for (float r : {0.5f, 1.0f, 2.4f, 4.8f})
        for (int64_t ns : {1, 16, 32}) {
            const BallQueryResult ref = ball_query_reference(xyz, xc, c, cc, r, ns);
            expect_same(run_fast(xyz, xc, c, cc, r, ns, 1), ref, "1 thread");
            expect_same(run_fast(xyz, xc, c, cc, r, ns, 2), ref, "2 threads");
            for (uint8_t e : ref.empty.to_vector<uint8_t>()) empties += e;
        }
    EXPECT_GT(empties, 0);  // the case has empty balls
}

TEST(BallQuery, EmptyFrameAndBadInput) {
    Tensor xyz = cloud({0, 0, 0});
    Tensor c = cloud({0, 0, 0, 1, 1, 1});
    BallQueryResult q = ball_query(xyz, {0, 1}, c, {1, 1}, 0.5f, 3);
    EXPECT_EQ(q.empty.to_vector<uint8_t>(), (std::vector<uint8_t>{1, 1}));
    expect_same(q, ball_query_reference(xyz, {0, 1}, c, {1, 1}, 0.5f, 3), "empty frame");
    EXPECT_NE(test::error_of([&] { ball_query(xyz, {1}, c, {1}, 0.5f, 3); }), "");
    EXPECT_NE(test::error_of([&] { ball_query(xyz, {1}, c, {2}, 0.f, 3); }), "");
}
