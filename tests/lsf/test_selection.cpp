// Tests of confidence-based selection (detectors/lsf/selection.h): the frame score on constructed
// boxes (strict IoU > threshold, mean of the matched scores, zero-padded GT rows, empty cases),
// the batch mean, the argmin with count weighting (ties to the first index, reported as ties, the
// weighting changing the choice, counts clipped at 1) and the seeded random mode.
#include <gtest/gtest.h>

#include "detectors/lsf/selection.h"
#include "lib/geometry/iou.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::det;

namespace {

// GT: a 4 x 2 x 2 box at the origin, heading 0. A prediction of length l at the same centre has
// 3-D IoU l / 4 exactly (axis-aligned, nested).
GtBoxes one_gt() {
    GtBoxes g;
    g.boxes = {0, 0, 0, 4, 2, 2, 0};
    g.labels = {1};
    return g;
}

Detections preds(const std::vector<std::pair<Box3D, float>>& v) {
    Detections d;
    for (const auto& [b, s] : v) {
        d.boxes.push_back(b);
        d.scores.push_back(s);
        d.labels.push_back(1);
    }
    return d;
}

Box3D centred(double l) { return Box3D{0, 0, 0, l, 2, 2, 0}; }

}  // namespace

TEST(Selection, FrameScoreIsMeanScoreOfMatches) {
    const GtBoxes gt = one_gt();
    // IoU 1 (0.9), IoU 0.75 (0.5), far away (0.99), IoU 0.5 (0.3): the first two match at 0.7.
    const Detections d = preds({{centred(4), 0.9f}, {centred(3), 0.5f}, {Box3D{30, 0, 0, 4, 2, 2, 0}, 0.99f},
                                {centred(2), 0.3f}});
    EXPECT_NEAR(frame_confidence(d, gt), (double(0.9f) + double(0.5f)) / 2, 1e-15);
    EXPECT_NEAR(frame_confidence(d, gt, 0.4), (double(0.9f) + double(0.5f) + double(0.3f)) / 3, 1e-15);
}

TEST(Selection, IouThresholdIsStrict) {
    const GtBoxes gt = one_gt();
    ASSERT_EQ(iou_3d(centred(2), Box3D{0, 0, 0, 4, 2, 2, 0}), 0.5);  // exactly at the threshold
    EXPECT_EQ(frame_confidence(preds({{centred(2), 0.8f}}), gt, 0.5), 0.0);
    EXPECT_EQ(frame_confidence(preds({{centred(2.0001), 0.8f}}), gt, 0.5), double(0.8f));
    // Around the default 0.7.
    EXPECT_EQ(frame_confidence(preds({{centred(2.84), 0.6f}}), gt), double(0.6f));  // IoU 0.71
    EXPECT_EQ(frame_confidence(preds({{centred(2.76), 0.6f}}), gt), 0.0);           // IoU 0.69
}

TEST(Selection, EmptyCasesAndPaddedGt) {
    const Detections d = preds({{centred(4), 0.9f}});
    EXPECT_EQ(frame_confidence(Detections{}, one_gt()), 0.0);  // no prediction
    EXPECT_EQ(frame_confidence(d, GtBoxes{}), 0.0);             // no GT
    GtBoxes padded;                                             // only padding rows
    padded.boxes.assign(14, 0.f);
    padded.labels = {0, 0};
    EXPECT_EQ(frame_confidence(d, padded), 0.0);
    // Trailing zero rows are dropped: the same score as without them.
    GtBoxes gt = one_gt();
    gt.boxes.insert(gt.boxes.end(), 14, 0.f);
    gt.labels.insert(gt.labels.end(), {0, 0});
    EXPECT_EQ(frame_confidence(d, gt), double(0.9f));
}

TEST(Selection, CandidateConfidenceIsBatchMean) {
    const std::vector<Detections> p{preds({{centred(4), 0.9f}}), preds({{centred(2), 0.8f}}), Detections{}};
    const std::vector<GtBoxes> g{one_gt(), one_gt(), one_gt()};
    EXPECT_NEAR(candidate_confidence(p, g), double(0.9f) / 3, 1e-15);  // frames 0.9, 0, 0
    EXPECT_NE(lsf::test::error_of([&] { candidate_confidence(p, {one_gt()}); }), "");
}

TEST(Selection, ArgminWithCountWeighting) {
    std::vector<int64_t> counts{0, 0, 0};
    Selection s = select_by_confidence({0.5, 0.2, 0.3}, &counts);
    EXPECT_EQ(s.selected, 1);
    EXPECT_FALSE(s.tie);
    EXPECT_EQ(counts, (std::vector<int64_t>{0, 1, 0}));
    ASSERT_EQ(s.weighted.size(), 3u);
    EXPECT_DOUBLE_EQ(s.weighted[1], 0.2 / 3);  // counts 0 clipped to 1: equal weights
    // Count weighting changes the choice: candidate 1 is less confident but was chosen 5 times.
    std::vector<int64_t> c2{1, 5};
    s = select_by_confidence({0.3, 0.2}, &c2);
    EXPECT_EQ(s.selected, 0);
    EXPECT_NEAR(s.weighted[0], 0.3 / 6, 1e-15);
    EXPECT_NEAR(s.weighted[1], 0.2 * 5 / 6, 1e-15);
    EXPECT_EQ(c2, (std::vector<int64_t>{2, 5}));
    std::vector<int64_t> c3{1, 1};
    EXPECT_EQ(select_by_confidence({0.3, 0.2}, &c3).selected, 1);
}

TEST(Selection, TiesGoToTheFirstIndexAndAreReported) {
    std::vector<int64_t> counts{0, 0, 0};
    Selection s = select_by_confidence({0, 0, 0}, &counts);  // nothing matched anywhere
    EXPECT_EQ(s.selected, 0);
    EXPECT_TRUE(s.tie);
    s = select_by_confidence({0, 0, 0}, &counts);  // still all zero: S = 0 whatever the weights
    EXPECT_EQ(s.selected, 0);
    EXPECT_TRUE(s.tie);
    EXPECT_EQ(counts, (std::vector<int64_t>{2, 0, 0}));
    std::vector<int64_t> c2{1, 1, 1};
    s = select_by_confidence({0.4, 0.2, 0.2}, &c2);  // tie between 1 and 2
    EXPECT_EQ(s.selected, 1);
    EXPECT_TRUE(s.tie);
}

TEST(Selection, RandomIsSeededAndUniform) {
    std::vector<int64_t> counts(3, 0);
    Rng a(42), b(42);
    for (int i = 0; i < 300; ++i) {
        Selection s = select_random(3, a, &counts);
        EXPECT_EQ(s.selected, int(b.below(3)));  // exactly one below(K) draw per call
        EXPECT_FALSE(s.tie);
        EXPECT_TRUE(s.confidence.empty());
    }
    EXPECT_EQ(counts[0] + counts[1] + counts[2], 300);
    for (int64_t c : counts) EXPECT_GT(c, 60);
    EXPECT_NE(lsf::test::error_of([&] { select_random(4, a, &counts); }), "");
}
