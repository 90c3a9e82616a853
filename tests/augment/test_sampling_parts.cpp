// GT sampling (database round trip, collision rules, pasted points), PA-AUG operators and RBRS:
// every point that was inside a box is inside its box afterwards, plus each operator's effect.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>

#include "lib/augment/beam_resample.h"
#include "lib/augment/gt_sampling.h"
#include "lib/augment/part_aware.h"
#include "lib/core/check.h"
#include "lib/geometry/iou.h"
#include "lib/io/io_util.h"
#include "lib/io/kitti.h"
#include "tests/augment/aug_test_util.h"

using namespace lsf;
using namespace lsf::augment;
using testing_util::make_scene;
using testing_util::owners_by_id;

namespace {
// A database of cars cut from scenes of other seeds, placed where the test scene is empty.
GtDatabase make_db(int n) {
    GtDatabase db;
    db.dim = 5;
    Rng rng(99);
    for (int k = 0; k < n; ++k) {
        GtEntry e;
        e.name = "Car";
        e.frame_id = "000000";
        e.difficulty = 1;
        e.box = Box3D{rng.uniform(-35, 35), rng.uniform(-35, 35), -0.95, 4.0, 1.7, 1.5, rng.uniform(-3, 3)};
        for (int i = 0; i < 50; ++i) {
            double lx = rng.uniform(-0.45, 0.45) * e.box.l, ly = rng.uniform(-0.45, 0.45) * e.box.w;
            double c = std::cos(e.box.yaw), s = std::sin(e.box.yaw);
            e.points.insert(e.points.end(), {float(lx * c - ly * s), float(lx * s + ly * c),
                                             float(rng.uniform(-0.45, 0.45) * e.box.h), 0.5f, -1.0f});
            e.ring.push_back(7);
        }
        db.entries.push_back(e);
    }
    return db;
}
}  // namespace

TEST(GtSampling, DatabaseFileRoundTripAndErrors) {
    GtDatabase db = make_db(5);
    db.entries[2].ring.clear();
    db.entries[3].points.clear();  // an object no ray hit (fully occluded) is a valid entry
    db.entries[3].ring.clear();
    std::string path = std::filesystem::temp_directory_path() / ("lsf_gtdb_" + std::to_string(::getpid()) + ".bin");
    save_gt_database(path, db);
    GtDatabase back = load_gt_database(path);
    ASSERT_EQ(back.entries.size(), 5u);
    EXPECT_EQ(back.dim, 5);
    for (size_t k = 0; k < 5; ++k) {
        EXPECT_EQ(back.entries[k].points, db.entries[k].points);
        EXPECT_EQ(back.entries[k].ring, db.entries[k].ring);
        EXPECT_EQ(back.entries[k].box.yaw, db.entries[k].box.yaw);
        EXPECT_EQ(back.entries[k].name, "Car");
    }
    std::vector<uint8_t> bytes = read_file_bytes(path);
    write_file_atomic(path, bytes.data(), bytes.size() - 3);
    try {
        load_gt_database(path);
        FAIL() << "truncated database accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("byte"), std::string::npos) << e.what();
    }
    std::filesystem::remove(path);
}

TEST(GtSampling, BuildsFromADatasetWithPointsRelativeToTheBox) {
    namespace fs = std::filesystem;
    std::string root = fs::temp_directory_path() / ("lsf_gtds_" + std::to_string(::getpid()));
    for (const char* d : {"training/velodyne", "training/label_2", "training/calib", "ImageSets"})
        fs::create_directories(root + "/" + d);
    Calib calib;  // LiDAR -> camera axis change, identity rectification
    calib.P2 = {721.5, 0, 609.5, 0, 0, 721.5, 172.8, 0, 0, 0, 1, 0};
    calib.R0_rect = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    calib.Tr_velo_to_cam = {0, -1, 0, 0, 0, 0, -1, 0, 1, 0, 0, 0};
    AugFrame f = make_scene(4);
    PointCloud pc;
    pc.dim = 4;
    for (int64_t i = 0; i < f.points.size(); ++i)
        pc.data.insert(pc.data.end(), f.points.point(i), f.points.point(i) + 4);
    std::vector<KittiObject> labels;
    for (size_t j = 0; j < f.boxes.size(); ++j) {
        KittiObject o;
        o.type = f.names[j];
        o.box = lidar_to_camera(f.boxes[j], calib);
        o.bbox = {100, 100, 200, 200};
        labels.push_back(o);
    }
    write_kitti_velodyne(root + "/training/velodyne/000000.bin", pc);
    write_kitti_label(root + "/training/label_2/000000.txt", labels);
    write_kitti_calib(root + "/training/calib/000000.txt", calib);
    write_image_set(root + "/ImageSets/train.txt", {"000000"});
    GtDatabase db = build_gt_database(KittiDataset(root));
    ASSERT_EQ(db.entries.size(), f.boxes.size());
    for (size_t j = 0; j < db.entries.size(); ++j) {
        const GtEntry& e = db.entries[j];
        EXPECT_EQ(e.name, f.names[j]);
        EXPECT_EQ(e.num_points(4), 200);
        EXPECT_EQ(e.difficulty, 0);
        EXPECT_NEAR(e.box.x, f.boxes[j].x, 1e-9);
        for (int64_t i = 0; i < e.num_points(4); ++i) {
            const float* p = e.points.data() + i * 4;
            EXPECT_TRUE(point_in_box(Box3D{0, 0, 0, e.box.l, e.box.w, e.box.h, e.box.yaw}, p[0], p[1], p[2]));
        }
    }
    fs::remove_all(root);
}

TEST(GtSampling, PastesFreeObjectsAndSkipsCollisions) {
    GtDatabase db = make_db(60);
    AugFrame f = make_scene(1);
    // A wall of scene points where database entry 0 would go: that entry must be skipped.
    const Box3D wall = db.entries[0].box;
    for (int k = 0; k < 30; ++k) {
        f.points.data.insert(f.points.data.end(),
                             {float(wall.x), float(wall.y), float(wall.z + 0.02 * k - 0.3), 0.2f, -2.0f});
        f.points.ring.push_back(1);
    }
    GtSamplingConfig cfg;
    cfg.sample_groups = {{"Car", 20}};
    cfg.min_points = {{"Car", 5}};
    Rng rng(7);
    size_t before = f.boxes.size();
    int existing_cars = 5;
    int n = gt_sample(db, cfg, rng, &f);
    EXPECT_GT(n, 3);
    EXPECT_LE(n, 20 - existing_cars);
    ASSERT_EQ(f.boxes.size(), before + size_t(n));
    EXPECT_EQ(f.points.ring.size(), size_t(f.points.size()));
    for (size_t a = 0; a < f.boxes.size(); ++a)
        for (size_t b = 0; b < a; ++b) EXPECT_EQ(iou_bev(f.boxes[a], f.boxes[b]), 0.0) << a << " " << b;
    for (size_t j = before; j < f.boxes.size(); ++j) {
        EXPECT_FALSE(std::fabs(f.boxes[j].x - wall.x) < 1e-12 && std::fabs(f.boxes[j].y - wall.y) < 1e-12);
        int inside = 0, pasted = 0;
        for (int64_t i = 0; i < f.points.size(); ++i) {
            const float* p = f.points.point(i);
            if (point_in_box(f.boxes[j], p[0], p[1], p[2])) {
                ++inside;
                pasted += p[4] == -1.0f;
            }
        }
        EXPECT_EQ(inside, 50);  // the object's points, and no scene point left inside
        EXPECT_EQ(pasted, 50);
    }
    // limit_whole_scene: a scene that already has the target gets nothing.
    cfg.sample_groups = {{"Car", 5}};
    AugFrame g = make_scene(1);
    EXPECT_EQ(gt_sample(db, cfg, rng, &g), 0);
}

TEST(PartAware, PartsOfACar) {
    EXPECT_EQ(part_count("Car"), 8);
    EXPECT_EQ(part_count("Pedestrian"), 4);
    std::set<int> seen;
    for (double u : {0.25, 0.75})
        for (double v : {0.25, 0.75})
            for (double w : {0.25, 0.75}) seen.insert(part_of("Car", u, v, w));
    EXPECT_EQ(seen.size(), 8u);
    EXPECT_EQ(*seen.rbegin(), 7);
}

TEST(PartAware, EachOperatorKeepsPointsInsideTheirBoxes) {
    struct Op {
        const char* name;
        PartAwareConfig cfg;
    };
    PartAwareConfig none;
    none.dropout_p = none.swap_p = none.mix_p = none.sparse_p = none.noise_p = 0;
    PartAwareConfig dropout = none, swap = none, mix = none, sparse = none, noise = none, jitter = none, all;
    jitter.jitter_p = 1;
    jitter.jitter_sigma = 0.3;
    dropout.dropout_p = 1;
    swap.swap_p = 1;
    mix.mix_p = 1;
    sparse.sparse_p = 1;
    sparse.sparse_points = 5;
    noise.noise_p = 1;
    for (Op op : {Op{"dropout", dropout}, Op{"swap", swap}, Op{"mix", mix}, Op{"sparse", sparse}, Op{"noise", noise},
                  Op{"jitter", jitter}, Op{"default", all}}) {
        AugFrame f = make_scene(2);
        std::vector<int> own = owners_by_id(f);
        std::map<int, int> count_before;
        for (int o : own)
            if (o >= 0) ++count_before[o];
        Rng rng(5);
        part_aware_augment(op.cfg, rng, &f);
        ASSERT_EQ(f.points.ring.size(), size_t(f.points.size())) << op.name;
        ASSERT_EQ(f.boxes.size(), 6u) << op.name;  // no box is emptied by dropping one part
        std::map<int, int> count_after;
        for (int64_t i = 0; i < f.points.size(); ++i) {
            const float* p = f.points.point(i);
            int id = int(p[4]);
            int box = -1;
            for (size_t j = 0; j < f.boxes.size(); ++j)
                if (point_in_box(f.boxes[j], p[0], p[1], p[2])) box = int(j);
            if (own[size_t(id)] < 0) {
                ASSERT_EQ(box, -1) << op.name << ": background point moved into a box";
            } else {
                ASSERT_GE(box, 0) << op.name << ": object point " << id << " left every box";
                ++count_after[box];
            }
        }
        for (int j = 0; j < 6; ++j) {
            int b = count_before[j], a = count_after[j];
            if (std::string(op.name) == "dropout") {
                EXPECT_LT(a, b) << "dropout box " << j;
                EXPECT_GT(a, b / 2);  // one part of 8 (or 4)
            } else if (std::string(op.name) == "sparse") {
                EXPECT_LE(a, 5 * part_count(f.names[size_t(j)])) << "sparse box " << j;
            } else if (std::string(op.name) == "noise") {
                EXPECT_EQ(a, b + 10 * part_count(f.names[size_t(j)])) << "noise box " << j;
            } else if (std::string(op.name) == "jitter") {
                EXPECT_EQ(a, b) << "jitter box " << j;
            } else if (std::string(op.name) == "mix") {
                if (f.names[size_t(j)] == "Car")
                    EXPECT_GT(a, b) << "mix box " << j;
                else
                    EXPECT_EQ(a, b) << "the only pedestrian has no donor";
            }
        }
    }
    // A box whose points all sit in one part disappears when that part is dropped.
    AugFrame f;
    f.points.dim = 5;
    f.boxes = {Box3D{10, 0, 0, 4, 2, 2, 0}};
    f.names = {"Pedestrian"};
    f.points.data = {11, 0.5f, 0.5f, 0, 0, 11.2f, -0.5f, 0.6f, 0, 1};  // both in part (u>=.5, w>=.5)
    PartAwareConfig d = dropout;
    d.dropout_parts = 4;
    Rng rng(1);
    part_aware_augment(d, rng, &f);
    EXPECT_TRUE(f.boxes.empty());
    EXPECT_EQ(f.points.size(), 0);
}

namespace {
// A 64-beam scan with a ring field and one box around part of it.
AugFrame scan_frame() {
    AugFrame f;
    f.points.dim = 5;
    for (int b = 0; b < 64; ++b) {
        double el = (2.0 - b * 26.0 / 63) * M_PI / 180;
        for (int k = 0; k < 720; ++k) {
            double az = 2 * M_PI * k / 720, r = 20;
            f.points.data.insert(f.points.data.end(),
                                 {float(r * std::cos(el) * std::cos(az)), float(r * std::cos(el) * std::sin(az)),
                                  float(r * std::sin(el)), 0.5f, float(f.points.size())});
            f.points.ring.push_back(uint8_t(b));
        }
    }
    f.boxes = {Box3D{19.5, 0, -2, 3, 4, 6, 0}};
    f.names = {"Car"};
    return f;
}
}  // namespace

TEST(BeamResample, DownsampleKeepsWholeBeamsWithTheirProbability) {
    double kept_sum = 0;
    for (uint64_t seed = 0; seed < 40; ++seed) {
        AugFrame f = scan_frame();
        std::vector<int> own = owners_by_id(f);
        Rng rng(seed);
        int kept = random_beam_downsample(BeamDownsampleConfig{}, rng, &f);
        kept_sum += kept;
        EXPECT_EQ(f.points.size(), int64_t(kept) * 720);  // whole beams
        std::set<int> rings(f.points.ring.begin(), f.points.ring.end());
        EXPECT_EQ(int(rings.size()), kept);
        for (int64_t i = 0; i < f.points.size(); ++i) {  // untouched points, still in their box
            int id = int(f.points.point(i)[4]);
            EXPECT_EQ(f.points.ring[size_t(i)], id / 720);
            if (own[size_t(id)] >= 0) {
                EXPECT_TRUE(point_in_box(f.boxes[0], f.points.point(i)[0], f.points.point(i)[1], f.points.point(i)[2]));
            }
        }
    }
    EXPECT_NEAR(kept_sum / 40, 64 * 0.34, 2.0);  // mean of the 0.53 -> 0.15 ramp
    BeamDownsampleConfig all;
    all.keep_prob.assign(64, 1.0);
    AugFrame f = scan_frame();
    Rng rng(1);
    EXPECT_EQ(random_beam_downsample(all, rng, &f), 64);
    EXPECT_EQ(f.points.size(), 64 * 720);
}

TEST(BeamResample, UpsampleAddsMidpointsBetweenAdjacentBeams) {
    AugFrame f = scan_frame();
    BeamUpsampleConfig cfg;
    cfg.pair_p = 1.0;
    Rng rng(3);
    int64_t added = random_beam_upsample(cfg, rng, &f);
    EXPECT_EQ(added, 63 * 720);  // every point of beams 0..62 has a partner at the same azimuth
    ASSERT_EQ(f.points.size(), 64 * 720 + added);
    ASSERT_EQ(f.points.ring.size(), size_t(f.points.size()));
    for (int64_t i = 64 * 720; i < f.points.size(); ++i) {
        const float* p = f.points.point(i);
        int b = f.points.ring[size_t(i)];
        double el = std::atan2(p[2], std::hypot(p[0], p[1])) * 180 / M_PI;
        double top = 2.0 - b * 26.0 / 63, bottom = 2.0 - (b + 1) * 26.0 / 63;
        EXPECT_NEAR(el, 0.5 * (top + bottom), 1e-3);
        EXPECT_NEAR(std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]), 20.0, 1e-3);
    }
    cfg.max_dphi = 1e-9;  // nothing is close enough... except exact azimuth matches
    AugFrame g = scan_frame();
    for (int64_t i = 0; i < g.points.size(); ++i)
        if (g.points.ring[size_t(i)] % 2) {  // rotate odd beams by half a step
            float* p = g.points.point(i);
            double az = std::atan2(p[1], p[0]) + M_PI / 720, rho = std::hypot(p[0], p[1]);
            p[0] = float(rho * std::cos(az));
            p[1] = float(rho * std::sin(az));
        }
    EXPECT_EQ(random_beam_upsample(cfg, rng, &g), 0);
}

TEST(GtSampling, PlacesSampledObjectsOnTheLocalGround) {
    GtDatabase db = make_db(1);
    db.entries[0].box.x = 15;
    db.entries[0].box.y = 3;
    AugFrame f;
    f.points.dim = 5;
    for (double x = 5; x < 25; x += 0.25)  // ground 0.7 m higher than in the database's frame
        for (double y = -5; y < 10; y += 0.25)
            f.points.data.insert(f.points.data.end(), {float(x), float(y), -1.0f, 0.2f, 0});
    GtSamplingConfig cfg;
    cfg.sample_groups = {{"Car", 1}};
    Rng rng(1);
    AugFrame g = f;
    ASSERT_EQ(gt_sample(db, cfg, rng, &g), 1);
    const Box3D& b = g.boxes[0];
    EXPECT_NEAR(b.z - b.h / 2, -1.0, 1e-6);
    int inside = 0;
    for (int64_t i = 0; i < g.points.size(); ++i)
        inside += point_in_box(b, g.points.point(i)[0], g.points.point(i)[1], g.points.point(i)[2]);
    EXPECT_EQ(inside, 50);  // the pasted points moved with the box; the ground inside it removed
    // Left at its database height the box would be buried 0.7 m deep: the ground points above its
    // bottom slab are a collision, so nothing is pasted.
    cfg.place_on_ground = false;
    AugFrame h = f;
    EXPECT_EQ(gt_sample(db, cfg, rng, &h), 0);
}

TEST(PartAware, JitterMovesObjectPointsOnly) {
    PartAwareConfig cfg;
    cfg.dropout_p = cfg.swap_p = cfg.mix_p = cfg.sparse_p = cfg.noise_p = 0;
    cfg.jitter_p = 1;
    cfg.jitter_sigma = 0.05;
    AugFrame f = make_scene(6);
    std::vector<int> own = owners_by_id(f);
    AugFrame g = f;
    Rng rng(2);
    part_aware_augment(cfg, rng, &g);
    ASSERT_EQ(g.points.size(), f.points.size());
    double moved = 0;
    int n = 0;
    for (int64_t i = 0; i < g.points.size(); ++i) {
        const float* q = g.points.point(i);
        const float* p = f.points.point(int64_t(q[4]));
        double d = std::hypot(q[0] - p[0], q[1] - p[1], q[2] - p[2]);
        if (own[size_t(q[4])] < 0) {
            EXPECT_EQ(d, 0.0);
        } else {
            moved += d;
            ++n;
        }
    }
    EXPECT_NEAR(moved / n, 0.05 * std::sqrt(8 / M_PI), 0.02);  // mean |N(0, s^2 I3)| = s sqrt(8/pi), less clamping
}
