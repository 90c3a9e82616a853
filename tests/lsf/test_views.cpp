// Tests of the candidate views (detectors/lsf/views.h): candidate names parse or fail naming the
// bad entry; the K views of a labelled 64-beam frame keep the beams and points docs/method.md
// lists; and one global augmentation replayed on the teacher and every candidate puts each point
// present in two views at bit-identical coordinates (boxes too).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "detectors/lsf/views.h"
#include "tests/test_util.h"

using namespace lsf;
using namespace lsf::det;
using lsf::test::error_of;

namespace {

// 64 beams x 12 points; column 3 = point id. ring 0 = highest beam (lib/beams convention).
PointCloud labelled_frame(beams::BeamLabels* labels) {
    PointCloud pc;
    pc.dim = 4;
    labels->beams = 64;
    labels->method = beams::BeamMethod::Ring;
    for (int ring = 0; ring < 64; ++ring)
        for (int j = 0; j < 12; ++j) {
            const double az = 2 * M_PI * ((j * 5) % 12) / 12.0 + 0.01 * ring;  // not in azimuth order
            const double r = 10 + ring * 0.1, z = 2.0 - ring * 0.05;
            pc.data.insert(pc.data.end(), {float(r * std::cos(az)), float(r * std::sin(az)), float(z),
                                           float(pc.size())});
            labels->ring.push_back(uint8_t(ring));
        }
    pc.ring = labels->ring;
    return pc;
}

}  // namespace

TEST(Views, CandidateNames) {
    CandidateDensity c = parse_candidate("16^");
    EXPECT_EQ(c.beams, 16);
    EXPECT_TRUE(c.halve);
    c = parse_candidate("64");
    EXPECT_EQ(c.beams, 64);
    EXPECT_FALSE(c.halve);
    for (const char* bad : {"", "^", "0", "064", "32*", "abc", "300", "16^^", " 32"})
        EXPECT_NE(error_of([&] { parse_candidate(bad); }).find(std::string("'") + bad + "'"), std::string::npos) << bad;
    EXPECT_EQ(parse_candidates({"64", "32", "32^", "16", "16^"}).size(), 5u);
    const std::string e = error_of([] { parse_candidates({"64", "32", "12x"}); });
    EXPECT_NE(e.find("entry 2"), std::string::npos) << e;
    EXPECT_NE(e.find("'12x'"), std::string::npos) << e;
    EXPECT_NE(error_of([] { parse_candidates({"64", "32", "64"}); }).find("twice"), std::string::npos);
    EXPECT_NE(error_of([] { parse_candidates({}); }), "");
}

TEST(Views, CandidateViewsKeepTheListedBeams) {
    beams::BeamLabels labels;
    const PointCloud pc = labelled_frame(&labels);
    const std::vector<PointCloud> v = make_candidate_views(pc, labels, parse_candidates({"64", "32", "32^", "16^"}));
    ASSERT_EQ(v.size(), 4u);
    EXPECT_EQ(v[0].data, pc.data);  // full density: every point, file order
    EXPECT_EQ(v[1].size(), 32 * 12);
    EXPECT_EQ(v[2].size(), 32 * 6);
    EXPECT_EQ(v[3].size(), 16 * 6);
    // Kept beams: ascending rank r = 63 - ring with r % ratio == 0 (the lowest beam always kept).
    const int ratio[4] = {1, 2, 2, 4};
    for (size_t k = 0; k < v.size(); ++k)
        for (int64_t i = 0; i < v[k].size(); ++i) {
            const int id = int(v[k].point(i)[3]);
            ASSERT_EQ((63 - labels.ring[size_t(id)]) % ratio[k], 0) << "view " << k << " point " << id;
            ASSERT_EQ(std::memcmp(v[k].point(i), pc.point(id), 4 * sizeof(float)), 0);
        }
    // '^' keeps positions 0, 2, 4, ... of each beam in azimuth order: azimuth steps 0, 2, 4, ... of 12.
    std::vector<int> per_beam(64, 0);
    for (int64_t i = 0; i < v[3].size(); ++i) ++per_beam[labels.ring[size_t(int(v[3].point(i)[3]))]];
    EXPECT_EQ(per_beam[63], 6);
    EXPECT_EQ(per_beam[62], 0);
    // A 32-beam frame has no '64' view.
    beams::BeamLabels l32 = labels;
    l32.beams = 32;
    for (auto& r : l32.ring) r = uint8_t(r / 2);
    const std::string e = error_of([&] { make_candidate_views(pc, l32, parse_candidates({"64"})); });
    EXPECT_NE(e.find("'64'"), std::string::npos) << e;
}

TEST(Views, SyncedGlobalAugmentationMovesEveryViewAlike) {
    beams::BeamLabels labels;
    const PointCloud pc = labelled_frame(&labels);
    augment::AugFrame teacher;
    teacher.points = pc;
    teacher.boxes = {Box3D{10, 1, -1, 4, 2, 1.5, 0.3}, Box3D{-5, 8, -1, 4.2, 1.9, 1.6, -2.0}};
    teacher.names = {"Car", "Car"};
    std::vector<augment::AugFrame> cands;
    for (PointCloud& v : make_candidate_views(pc, labels, parse_candidates({"64", "32", "16^"}))) {
        augment::AugFrame f;
        f.points = std::move(v);
        f.boxes = teacher.boxes;
        f.names = teacher.names;
        cands.push_back(std::move(f));
    }
    augment::GlobalAugConfig cfg;
    cfg.flip_y = true;
    Rng rng(7);
    const augment::GlobalParams p = augment_views_synced(cfg, rng, &teacher, &cands);
    EXPECT_NE(p.rotation, 0.0);
    EXPECT_NE(std::memcmp(teacher.points.point(5), pc.point(5), 3 * sizeof(float)), 0);  // it did move
    std::vector<int64_t> row_of(size_t(pc.size()), -1);
    for (int64_t i = 0; i < teacher.points.size(); ++i) row_of[size_t(int(teacher.points.point(i)[3]))] = i;
    for (size_t k = 0; k < cands.size(); ++k) {
        for (int64_t i = 0; i < cands[k].points.size(); ++i) {
            const int64_t t = row_of[size_t(int(cands[k].points.point(i)[3]))];
            ASSERT_GE(t, 0);
            ASSERT_EQ(std::memcmp(cands[k].points.point(i), teacher.points.point(t), 4 * sizeof(float)), 0)
                << "candidate " << k << " point " << i;
        }
        for (size_t j = 0; j < teacher.boxes.size(); ++j) {
            EXPECT_EQ(cands[k].boxes[j].x, teacher.boxes[j].x);
            EXPECT_EQ(cands[k].boxes[j].y, teacher.boxes[j].y);
            EXPECT_EQ(cands[k].boxes[j].l, teacher.boxes[j].l);
            EXPECT_EQ(cands[k].boxes[j].yaw, teacher.boxes[j].yaw);
        }
    }
    // The candidates draw nothing: the rng advanced by one draw_global only.
    Rng fresh(7);
    augment::draw_global(cfg, fresh);
    EXPECT_EQ(rng.next_u64(), fresh.next_u64());
}
