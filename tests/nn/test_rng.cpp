// lsf::Rng: known first values (SplitMix64's published vector for seed 1234567; xoshiro256**
// values computed with an independent 20-line Python transcription of the authors' C code),
// determinism, state save/restore, distribution sanity and range edge cases.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "lib/core/check.h"
#include "lib/core/rng.h"

using namespace lsf;

TEST(Rng, SplitMix64KnownVector) {
    uint64_t x = 1234567;
    const uint64_t expect[5] = {6457827717110365317ull, 3203168211198807973ull, 9817491932198370423ull,
                                4593380528125082431ull, 16408922859458223821ull};
    for (uint64_t e : expect) EXPECT_EQ(splitmix64_next(x), e);
}

TEST(Rng, XoshiroKnownFirstValues) {
    Rng r(42);
    EXPECT_EQ(r.next_u64(), 1546998764402558742ull);
    EXPECT_EQ(r.next_u64(), 6990951692964543102ull);
    EXPECT_EQ(r.next_u64(), 12544586762248559009ull);
    EXPECT_EQ(r.next_u64(), 17057574109182124193ull);
    Rng u(42);
    EXPECT_DOUBLE_EQ(u.uniform(), 0.08386297105988216);
    EXPECT_DOUBLE_EQ(u.uniform(), 0.3789802506626686);
    Rng b(7);
    const int64_t ints[6] = {7, 2, 8, 9, 9, 8};
    for (int64_t e : ints) EXPECT_EQ(int64_t(b.below(10)), e);
    Rng n(3);
    EXPECT_NEAR(n.normal(), -0.9721068514561665, 1e-15);
    Rng s(11);
    std::vector<int> v{0, 1, 2, 3, 4, 5, 6, 7};
    s.shuffle(v);
    EXPECT_EQ(v, (std::vector<int>{4, 5, 3, 6, 2, 7, 0, 1}));
}

TEST(Rng, DeterministicAndStateRoundTrip) {
    Rng a(123), b(123), c(124);
    for (int i = 0; i < 100; ++i) EXPECT_EQ(a.next_u64(), b.next_u64());
    EXPECT_NE(Rng(123).next_u64(), c.next_u64());
    RngState saved = a.state();
    std::vector<double> first;
    for (int i = 0; i < 10; ++i) first.push_back(a.normal());
    Rng d(999);
    d.set_state(saved);
    for (int i = 0; i < 10; ++i) EXPECT_EQ(d.normal(), first[size_t(i)]);
    EXPECT_THROW(d.set_state(RngState{0, 0, 0, 0}), Error);
    EXPECT_NE(Rng::from_stream(5, 0).next_u64(), Rng::from_stream(5, 1).next_u64());
    EXPECT_EQ(Rng::from_stream(5, 1).next_u64(), Rng::from_stream(5, 1).next_u64());
}

TEST(Rng, RangesAndMoments) {
    Rng r(2024);
    const int n = 200000;
    double s = 0, s2 = 0, u = 0;
    int64_t lo = 0, hi = 0;
    for (int i = 0; i < n; ++i) {
        double x = r.normal();
        s += x;
        s2 += x * x;
        double v = r.uniform();
        ASSERT_TRUE(v >= 0.0 && v < 1.0);
        u += v;
        float f = r.uniform_f32();
        ASSERT_TRUE(f >= 0.0f && f < 1.0f);
        int64_t k = r.integer(-3, 3);
        ASSERT_TRUE(k >= -3 && k <= 3);
        lo += k == -3;
        hi += k == 3;
    }
    // Standard errors: mean 1/sqrt(n) = 0.0022, var sqrt(2/n) = 0.0032, uniform 0.29/sqrt(n).
    EXPECT_NEAR(s / n, 0.0, 0.01);
    EXPECT_NEAR(s2 / n, 1.0, 0.015);
    EXPECT_NEAR(u / n, 0.5, 0.004);
    EXPECT_NEAR(double(lo) / n, 1.0 / 7, 0.005);  // both ends reached, evenly
    EXPECT_NEAR(double(hi) / n, 1.0 / 7, 0.005);
    EXPECT_EQ(r.integer(5, 5), 5);
    EXPECT_THROW(r.integer(2, 1), Error);
    EXPECT_THROW(r.below(0), Error);
    (void)r.integer(INT64_MIN, INT64_MAX);  // full range: no overflow trap
    std::vector<int64_t> p = r.permutation(50);
    EXPECT_EQ(std::set<int64_t>(p.begin(), p.end()).size(), 50u);
    EXPECT_EQ(*std::min_element(p.begin(), p.end()), 0);
    EXPECT_EQ(*std::max_element(p.begin(), p.end()), 49);
}
