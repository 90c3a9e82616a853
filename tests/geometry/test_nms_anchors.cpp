// Tests of lib/geometry/nms.h (against a brute-force greedy reference written from the
// definition) and lib/geometry/anchors.h (KITTI anchor grid of docs/detectors.md, ResidualCoder
// hand values and round trips, direction bins).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "lib/geometry/anchors.h"
#include "lib/geometry/iou.h"
#include "lib/geometry/nms.h"

using namespace lsf;

namespace {
const double kPi = 3.14159265358979323846;

// Definition: repeatedly take the highest-scored remaining box (ties: lower index), drop every
// remaining box whose IoU with it is > thr. No top-k, no shortcuts.
std::vector<int> nms_reference(const std::vector<Box3D>& b, const std::vector<double>& s, double thr) {
    std::vector<char> alive(b.size(), 1);
    std::vector<int> keep;
    while (true) {
        int best = -1;
        for (size_t i = 0; i < b.size(); ++i)
            if (alive[i] && (best < 0 || s[i] > s[best])) best = int(i);
        if (best < 0) break;
        keep.push_back(best);
        alive[best] = 0;
        for (size_t i = 0; i < b.size(); ++i)
            if (alive[i] && iou_bev(b[best], b[i]) > thr) alive[i] = 0;
    }
    return keep;
}

void random_scene(std::mt19937& rng, int n, std::vector<Box3D>* b, std::vector<double>* s) {
    std::uniform_real_distribution<double> u(0, 1);
    b->clear();
    s->clear();
    for (int i = 0; i < n; ++i) {
        b->push_back({10 * u(rng), 10 * u(rng), 0, 1 + 3 * u(rng), 1 + u(rng), 1.5, 6 * u(rng)});
        s->push_back(std::round(u(rng) * 50) / 50);  // many ties
    }
}
}  // namespace

TEST(Nms, MatchesBruteForce) {
    std::mt19937 rng(21);
    for (int t = 0; t < 30; ++t) {
        std::vector<Box3D> b;
        std::vector<double> s;
        random_scene(rng, 150, &b, &s);
        for (double thr : {0.01, 0.1, 0.5, 0.7}) {
            NmsConfig cfg;
            cfg.iou_thresh = thr;
            const auto got = nms_bev(b, s, cfg);
            ASSERT_EQ(got, nms_reference(b, s, thr)) << "scene " << t << " thr " << thr;
        }
    }
}

TEST(Nms, TopKScoreThreshAndStrictIou) {
    std::mt19937 rng(22);
    std::vector<Box3D> b;
    std::vector<double> s;
    random_scene(rng, 200, &b, &s);
    NmsConfig cfg;
    cfg.iou_thresh = 0.1;
    cfg.pre_max = 50;
    cfg.post_max = 7;
    cfg.score_thresh = 0.3;
    // Reference: filter, stable sort, top 50, brute-force NMS, first 7.
    std::vector<int> idx;
    for (size_t i = 0; i < b.size(); ++i)
        if (s[i] >= 0.3) idx.push_back(int(i));
    std::stable_sort(idx.begin(), idx.end(), [&](int x, int y) { return s[x] > s[y]; });
    idx.resize(50);
    std::vector<Box3D> bb;
    std::vector<double> ss;
    for (int i : idx) bb.push_back(b[i]), ss.push_back(s[i]);
    auto ref = nms_reference(bb, ss, 0.1);
    ref.resize(std::min<size_t>(ref.size(), 7));
    const auto got = nms_bev(b, s, cfg);
    ASSERT_EQ(got.size(), ref.size());
    for (size_t k = 0; k < ref.size(); ++k) EXPECT_EQ(got[k], idx[ref[k]]);
    // Exactly at the threshold a box survives (suppression needs IoU > thr): unit squares
    // offset 0.5 have IoU 1/3.
    std::vector<Box3D> two = {{0, 0, 0, 1, 1, 1, 0}, {0.5, 0, 0, 1, 1, 1, 0}};
    NmsConfig at;
    at.iou_thresh = iou_bev(two[0], two[1]);
    EXPECT_EQ(nms_bev(two, {0.9, 0.8}, at).size(), 2u);
    at.iou_thresh -= 1e-9;
    EXPECT_EQ(nms_bev(two, {0.9, 0.8}, at).size(), 1u);
}

TEST(Nms, ClassWiseAndAxisAligned) {
    // Two overlapping boxes of different classes both survive class-wise NMS.
    std::vector<Box3D> b = {{0, 0, 0, 4, 2, 1, 0}, {0.1, 0, 0, 4, 2, 1, 0}, {0.2, 0, 0, 4, 2, 1, 0}};
    std::vector<double> s = {0.5, 0.9, 0.7};
    NmsConfig cfg;
    cfg.iou_thresh = 0.1;
    EXPECT_EQ(nms_bev(b, s, cfg), std::vector<int>({1}));
    EXPECT_EQ(nms_class_wise(b, s, {0, 1, 0}, cfg), std::vector<int>({1, 2}));
    // Axis-aligned NMS ignores yaw: a box rotated 90 deg still fully overlaps.
    std::vector<Box3D> r = {{0, 0, 0, 4, 2, 1, 0}, {0, 0, 0, 4, 2, 1, kPi / 2}};
    cfg.iou_thresh = 0.5;
    cfg.rotated = false;
    EXPECT_EQ(nms_bev(r, {0.9, 0.8}, cfg).size(), 1u);
    cfg.rotated = true;  // rotated: IoU = 4 / 12 <= 0.5
    EXPECT_EQ(nms_bev(r, {0.9, 0.8}, cfg).size(), 2u);
}

TEST(Anchors, KittiCarGrid) {
    const std::array<double, 6> range = {0, -40, -3, 70.4, 40, 1};
    const std::array<int, 2> fm = {176, 200};  // the KITTI BEV map (GridInfo, tests/sparse)
    AnchorConfig cfg;
    cfg.sizes = {{3.9, 1.6, 1.56}};
    cfg.rotations = {0, 1.57};
    cfg.bottom_heights = {-1.78};
    const auto a = generate_anchors(range, fm[0], fm[1], cfg);
    ASSERT_EQ(a.size(), 70400u * 7);
    // Memory order (z, y, x, size, rot): anchor 1 is (x0, y0) rotated; anchor 2 is the next x.
    EXPECT_FLOAT_EQ(a[0], 0.0f);
    EXPECT_FLOAT_EQ(a[1], -40.0f);
    EXPECT_NEAR(a[2], -1.0, 1e-6);  // centre z = bottom + h/2
    EXPECT_FLOAT_EQ(a[6], 0.0f);
    EXPECT_FLOAT_EQ(a[7 + 6], 1.57f);
    EXPECT_NEAR(a[14], 70.4 / 175, 1e-5);                   // KITTI x step 0.4023
    const size_t row = 176 * 2 * 7;
    EXPECT_NEAR(a[row + 1], -40 + 80.0 / 199, 1e-5);        // y step 0.4020
    EXPECT_NEAR(a[a.size() - 7], 70.4, 1e-5);               // end points included
    EXPECT_NEAR(a[a.size() - 6], 40.0, 1e-5);
    cfg.align_center = true;
    const auto c = generate_anchors(range, fm[0], fm[1], cfg);
    EXPECT_NEAR(c[0], 0.2, 1e-6);
    EXPECT_NEAR(c[1], -39.8, 1e-5);
}

TEST(Anchors, ResidualCoderHandValuesAndRoundTrip) {
    const float anchor[7] = {10, 5, -1, 3.9f, 1.6f, 1.56f, 0};
    const float gt[7] = {11, 4, -0.5f, 4.2f, 1.7f, 1.5f, 0.3f};
    ResidualCoder coder;
    float code[7], back[7];
    coder.encode(gt, anchor, 1, code);
    const double d = std::sqrt(3.9 * 3.9 + 1.6 * 1.6);
    EXPECT_NEAR(code[0], 1 / d, 1e-6);
    EXPECT_NEAR(code[1], -1 / d, 1e-6);
    EXPECT_NEAR(code[2], 0.5 / 1.56, 1e-6);
    EXPECT_NEAR(code[3], std::log(4.2 / 3.9), 1e-6);
    EXPECT_NEAR(code[5], std::log(1.5 / 1.56), 1e-6);
    EXPECT_NEAR(code[6], 0.3, 1e-6);
    coder.decode(code, anchor, 1, back);
    for (int k = 0; k < 7; ++k) EXPECT_NEAR(back[k], gt[k], 1e-5);

    // sin/cos angle encoding and two extra dims (velocities): code size 10.
    ResidualCoder c2;
    c2.box_dim = 9;
    c2.encode_angle_by_sincos = true;
    ASSERT_EQ(c2.code_size(), 10);
    std::mt19937 rng(4);
    std::uniform_real_distribution<float> u(0.5f, 3.0f);
    std::vector<float> g(9 * 50), a(9 * 50), cd(10 * 50), out(9 * 50);
    for (int i = 0; i < 50 * 9; ++i) g[i] = u(rng), a[i] = u(rng);
    for (int i = 0; i < 50; ++i) g[i * 9 + 6] = u(rng) * 2 - 3;  // heading in (-2, 3)
    c2.encode(g.data(), a.data(), 50, cd.data());
    c2.decode(cd.data(), a.data(), 50, out.data());
    for (int i = 0; i < 50; ++i)
        for (int k = 0; k < 9; ++k) {
            if (k == 6) EXPECT_NEAR(std::remainder(out[i * 9 + 6] - g[i * 9 + 6], 2 * kPi), 0, 1e-5);
            else EXPECT_NEAR(out[i * 9 + k], g[i * 9 + k], 2e-5) << i << " " << k;
        }
    // Sizes are clamped before the log.
    const float tiny[7] = {0, 0, 0, 0, 1, 1, 0};
    coder.encode(tiny, anchor, 1, code);
    EXPECT_NEAR(code[3], std::log(1e-5 / 3.9), 1e-4);
}

TEST(Anchors, DirectionBins) {
    // Target bin = floor(limit_period(r - 0.78539, 0, 2pi) / pi).
    EXPECT_EQ(direction_bin_target(0.0), 1);        // 0 - pi/4 wraps to 7pi/4 -> bin 1
    EXPECT_EQ(direction_bin_target(1.0), 0);
    EXPECT_EQ(direction_bin_target(kPi), 0);
    EXPECT_EQ(direction_bin_target(4.0), 1);
    EXPECT_EQ(direction_bin_target(-2.0), 1);
    // Decoding with the target bin recovers every heading modulo 2pi.
    for (double r = -7; r < 7; r += 0.37) {
        const int bin = direction_bin_target(r);
        const double dec = apply_direction_bin(r + kPi * 3, bin);  // box regression is pi-ambiguous
        EXPECT_NEAR(std::remainder(dec - r, 2 * kPi), 0, 1e-9) << r;
    }
    EXPECT_EQ(direction_bin_target(2.0, 0.0, 4), 1);  // 4 bins of pi/2
}
