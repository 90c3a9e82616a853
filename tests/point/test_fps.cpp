// Farthest point sampling: hand cases, the repeat rule, an emulation of OpenPCDet's CUDA block
// (strided thread scans + the shared-memory tree reduction) as the oracle of the tie rule, and the
// fast kernel bit-identical to the reference at 1 and 2 threads, on lattices full of ties and on the
// real KITTI frame.
#include <cstdio>

#include "lib/point/fps.h"
#include "lib/core/rng.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::point;

namespace {

Tensor cloud(const std::vector<float>& v) { return Tensor::from_vector<float>(v, {int64_t(v.size() / 3), 3}); }

// Integer lattice points (exact distances: many ties), some duplicated, in a shuffled order.
Tensor lattice(int64_t n, uint64_t seed) {
    Rng rng(seed);
    std::vector<float> v;
    for (int64_t i = 0; i < n; ++i) {
        v.push_back(float(rng.integer(-20, 20)));
        v.push_back(float(rng.integer(-20, 20)));
        v.push_back(float(rng.integer(-2, 2)));
    }
    return cloud(v);
}

Tensor gaussian_cloud(int64_t n, uint64_t seed) {
    Rng rng(seed);
    std::vector<float> v;
    for (int64_t i = 0; i < 3 * n; ++i) v.push_back(float(rng.normal(0, 10)));
    return cloud(v);
}

// OpenPCDet's farthest_point_sampling_kernel for one frame, thread by thread.
std::vector<int64_t> cuda_emulation(const Tensor& xyz, int64_t m) {
    const int64_t n = xyz.size(0), T = fps_cuda_block_size(n);
    const float* p = xyz.data<float>();
    const size_t un = static_cast<size_t>(n), uT = static_cast<size_t>(T), um = static_cast<size_t>(m);
    std::vector<float> temp(un, 1e10f), dists(uT);
    std::vector<int64_t> di(uT), out(um);
    int64_t old = 0;
    out[0] = 0;
    for (int64_t j = 1; j < m; ++j) {
        for (int64_t tid = 0; tid < T; ++tid) {
            int64_t besti = 0;
            float best = -1;
            for (int64_t k = tid; k < n; k += T) {
                float dx = p[k * 3] - p[old * 3], dy = p[k * 3 + 1] - p[old * 3 + 1], dz = p[k * 3 + 2] - p[old * 3 + 2];
                float d = dx * dx + dy * dy + dz * dz;
                float d2 = std::min(d, temp[size_t(k)]);
                temp[size_t(k)] = d2;
                besti = d2 > best ? k : besti;
                best = d2 > best ? d2 : best;
            }
            dists[size_t(tid)] = best;
            di[size_t(tid)] = besti;
        }
        for (int64_t s = T / 2; s >= 1; s /= 2)
            for (int64_t tid = 0; tid < s; ++tid) {
                const float v1 = dists[size_t(tid)], v2 = dists[size_t(tid + s)];
                const int64_t i1 = di[size_t(tid)], i2 = di[size_t(tid + s)];
                dists[size_t(tid)] = std::max(v1, v2);
                di[size_t(tid)] = v2 > v1 ? i2 : i1;
            }
        old = di[0];
        out[size_t(j)] = old;
    }
    return out;
}

std::vector<int64_t> run_fast(const Tensor& xyz, const std::vector<int64_t>& cnt, int64_t m, FpsTie tie, int threads) {
#ifdef _OPENMP
    const int prev = omp_get_max_threads();
    omp_set_num_threads(threads);
#endif
    // 8192 points per thread: one frame of 20k points is split over 2 threads.
    std::vector<int64_t> r = farthest_point_sample(xyz, cnt, m, tie, 8192).to_vector<int64_t>();
#ifdef _OPENMP
    omp_set_num_threads(prev);
#endif
    return r;
}

}  // namespace

TEST(Fps, HandCaseOnALine) {
    // 0, 1, 2, 3, 10 on x: from 0 the farthest is 10 (index 4); then 2 or 3? min dists 0:0 1:1 2:4 3:9
    // vs 10: 3 -> 49 so min(9, 49) = 9 ... index 3 (9) beats index 2 (4); then index 2 or 1: 1 -> 1,
    // 2 -> min(4, 1) = 1: a tie, lowest index 1 (T = 4: bit-reversed 1 = 2, 2 = 1 -> CUDA takes 2).
    Tensor x = cloud({0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0, 0, 10, 0, 0});
    EXPECT_EQ(farthest_point_sample_reference(x, {5}, 4, FpsTie::lowest_index).to_vector<int64_t>(),
              (std::vector<int64_t>{0, 4, 3, 1}));
    EXPECT_EQ(farthest_point_sample_reference(x, {5}, 4, FpsTie::openpcdet_cuda).to_vector<int64_t>(),
              (std::vector<int64_t>{0, 4, 3, 2}));
    EXPECT_EQ(cuda_emulation(x, 4), (std::vector<int64_t>{0, 4, 3, 2}));
    EXPECT_EQ(fps_cuda_block_size(5), 4);
    EXPECT_EQ(fps_cuda_block_size(1024), 1024);
    EXPECT_EQ(fps_cuda_block_size(200000), 1024);
}

TEST(Fps, FewerPointsThanKeypointsRepeatTheFirstPicks) {
    Tensor x = gaussian_cloud(5, 3);
    std::vector<int64_t> r = farthest_point_sample(x, {5}, 12).to_vector<int64_t>();
    std::vector<int64_t> first = farthest_point_sample_reference(x, {5}, 5).to_vector<int64_t>();
    ASSERT_EQ(r.size(), 12u);
    for (size_t j = 0; j < 12; ++j) EXPECT_EQ(r[j], first[j % 5]) << j;
    EXPECT_EQ(std::set<int64_t>(first.begin(), first.end()).size(), 5u);  // distinct points: each once
}

TEST(Fps, ReferenceMatchesTheCudaBlockEmulationOnTies) {
    for (int64_t n : {7, 64, 100, 1500}) {
        Tensor x = lattice(n, uint64_t(n));
        const int64_t m = std::min<int64_t>(n, 40);
        EXPECT_EQ(farthest_point_sample_reference(x, {n}, m).to_vector<int64_t>(), cuda_emulation(x, m)) << n;
    }
    // The rules do differ on these ties (so the test can tell them apart).
    Tensor x = lattice(1500, 1500);
    EXPECT_NE(farthest_point_sample_reference(x, {1500}, 40, FpsTie::lowest_index).to_vector<int64_t>(),
              cuda_emulation(x, 40));
}

TEST(Fps, FastIsBitIdenticalToReferenceAtOneAndTwoThreads) {
    // One big frame (chunked over threads), and three stacked frames (parallel over frames).
    Tensor big = lattice(20003, 7);  // not a multiple of 8: scalar tails in both chunks
    Tensor stacked = concat({lattice(3000, 8), gaussian_cloud(17000, 9), lattice(50, 10)}, 0);
    const std::vector<int64_t> cnt = {3000, 17000, 50};
    for (FpsTie tie : {FpsTie::openpcdet_cuda, FpsTie::lowest_index}) {
        const std::vector<int64_t> ref = farthest_point_sample_reference(big, {20003}, 300, tie).to_vector<int64_t>();
        EXPECT_EQ(run_fast(big, {20003}, 300, tie, 1), ref);
        EXPECT_EQ(run_fast(big, {20003}, 300, tie, 2), ref);
        const std::vector<int64_t> sref = farthest_point_sample_reference(stacked, cnt, 120, tie).to_vector<int64_t>();
        EXPECT_EQ(run_fast(stacked, cnt, 120, tie, 1), sref);
        EXPECT_EQ(run_fast(stacked, cnt, 120, tie, 2), sref);
        for (size_t j = 0; j < sref.size(); ++j) {  // indices stay inside their frame
            const int64_t b = int64_t(j) / 120, lo = b == 0 ? 0 : (b == 1 ? 3000 : 20000);
            EXPECT_GE(sref[j], lo);
            EXPECT_LT(sref[j], lo + cnt[size_t(b)]);
        }
    }
}

TEST(Fps, RealKittiFrame) {
    const std::string dir = test::real_data_dir();
    if (dir.empty()) GTEST_SKIP() << "no real data";
    FILE* f = std::fopen((dir + "/kitti_openpcdet_pr653/training/velodyne/000000.bin").c_str(), "rb");
    if (!f) GTEST_SKIP() << "no KITTI frame 000000";
    std::vector<float> raw(4 * 200000);
    const size_t n = std::fread(raw.data(), 16, 200000, f);
    std::fclose(f);
    std::vector<float> v;
    for (size_t i = 0; i < n; ++i) v.insert(v.end(), raw.begin() + 4 * i, raw.begin() + 4 * i + 3);
    Tensor x = cloud(v);
    const std::vector<int64_t> ref = farthest_point_sample_reference(x, {int64_t(n)}, 512).to_vector<int64_t>();
    EXPECT_EQ(run_fast(x, {int64_t(n)}, 512, FpsTie::openpcdet_cuda, 1), ref);
    EXPECT_EQ(run_fast(x, {int64_t(n)}, 512, FpsTie::openpcdet_cuda, 2), ref);
    EXPECT_EQ(std::set<int64_t>(ref.begin(), ref.end()).size(), 512u);
}

TEST(Fps, RejectsBadInput) {
    Tensor x = gaussian_cloud(10, 1);
    EXPECT_NE(test::error_of([&] { farthest_point_sample(x, {4, 5}, 3); }).find("sum to 9"), std::string::npos);
    EXPECT_NE(test::error_of([&] { farthest_point_sample(x, {10, 0}, 3); }), "");
    EXPECT_NE(test::error_of([&] { farthest_point_sample(x.to(DType::f64), {10}, 3); }), "");
}
