// Tests of lib/eval/eval_report.h (folder loading and its errors, JSON, Closed Gap), of the
// synthetic detector, and of the evaluation on the real KITTI labels (LSF_REAL_DATA_DIR): labels
// evaluated against themselves score (n-1)/40 with n counted here from the difficulty rules, and
// projected 3-D label boxes agree with the annotated 2-D boxes.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "lib/core/check.h"
#include "lib/eval/eval_report.h"
#include "lib/eval/synthetic.h"
#include "lib/geometry/transforms.h"
#include "lib/io/kitti.h"

using namespace lsf;
using namespace lsf::eval;
namespace fs = std::filesystem;

namespace {
std::string real_root() {
#ifdef LSF_REAL_DATA_DIR
    return std::string(LSF_REAL_DATA_DIR) + "/kitti_openpcdet_pr653/training";
#else
    return "";
#endif
}

fs::path temp_dir(const char* name) {
    fs::path p = fs::temp_directory_path() / (std::string("lsf_eval_test_") + name + "_" +
                                              std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p / "labels");
    fs::create_directories(p / "results");
    return p;
}
}  // namespace

TEST(EvalReport, LoadsFoldersAndNamesMissingFiles) {
    const fs::path d = temp_dir("load");
    for (int f = 0; f < 3; ++f) {
        write_kitti_label((d / "labels" / (kitti_frame_id(f) + ".txt")).string(), random_label_frame(1, f));
        if (f != 1) {
            write_kitti_result((d / "results" / (kitti_frame_id(f) + ".txt")).string(),
                               jitter_detections(random_label_frame(1, f), {}, 2, f), 4);
        }
    }
    try {
        load_eval_set((d / "labels").string(), (d / "results").string(), "");
        FAIL() << "missing result file not reported";
    } catch (const lsf::Error& e) {
        EXPECT_NE(std::string(e.what()).find("000001.txt"), std::string::npos) << e.what();
    }
    std::ofstream((d / "results" / "000001.txt").string()).close();  // empty = no detections
    EvalSet s = load_eval_set((d / "labels").string(), (d / "results").string(), "");
    ASSERT_EQ(s.frames, std::vector<std::string>({"000000", "000001", "000002"}));
    EXPECT_TRUE(s.det[1].empty());
    EXPECT_EQ(s.gt[2].size(), random_label_frame(1, 2).size());
    write_image_set((d / "frames.txt").string(), {"000002", "000000"});
    s = load_eval_set((d / "labels").string(), (d / "results").string(), (d / "frames.txt").string());
    ASSERT_EQ(s.frames, std::vector<std::string>({"000002", "000000"}));
    write_image_set((d / "frames.txt").string(), {"000007"});
    EXPECT_THROW(load_eval_set((d / "labels").string(), (d / "results").string(),
                               (d / "frames.txt").string()), lsf::Error);
    fs::remove_all(d);
}

TEST(EvalReport, ParsesAnyTypeLikeTheDevkit) {
    const auto o = parse_eval_objects(
        "car -1 -1 0.1 10 20 110 80 1.5 1.6 3.9 1 1.6 20 0.1 -0.25\n\nBus -1 -1 0 0 0 1 1 1 1 1 0 0 5 0 0.5\n",
        true, "r.txt");
    ASSERT_EQ(o.size(), 2u);
    EXPECT_EQ(o[0].type, "car");
    EXPECT_EQ(o[0].score, -0.25);
    EXPECT_EQ(o[0].box.z, 20);
    EXPECT_EQ(o[1].type, "Bus");
    // A lowercase "car" detection counts for Car (case-insensitive, as strcasecmp in the devkit).
    KittiObject g = o[0];
    g.truncated = 0;
    g.occluded = 0;
    g.type = "Car";
    const EvalResult r = evaluate_kitti({{g, g}}, {{o[0], o[0]}}, {});
    EXPECT_TRUE(r.classes[0].evaluated);
    EXPECT_NEAR(ap_r40(r.classes[0].precision[0][k3d][1]), 2.5, 1e-9);
    try {
        parse_eval_objects("Car 0 0 0 1 2 3\n", true, "bad.txt");
        FAIL();
    } catch (const lsf::Error& e) {
        EXPECT_NE(std::string(e.what()).find("bad.txt:1"), std::string::npos) << e.what();
    }
    EXPECT_THROW(parse_eval_objects("Car 0 0.5 0 1 2 3 4 1 1 1 0 0 5 0\n", false, "l.txt"), lsf::Error);
    EXPECT_THROW(parse_eval_objects("Car 0 0 nan 1 2 3 4 1 1 1 0 0 5 0 1\n", true, "r.txt"), lsf::Error);
}

TEST(EvalReport, JsonAndClosedGap) {
    std::vector<std::vector<KittiObject>> g, det;
    for (int f = 0; f < 50; ++f) {
        g.push_back(random_label_frame(3, f));
        det.push_back(jitter_detections(g.back(), {}, 3, f));
    }
    const EvalResult r = evaluate_kitti(g, det, {});
    const ApTable t = ap_table(r, true);
    ASSERT_TRUE(t.count("Car"));
    EXPECT_NEAR(t.at("Car").at("3d").at("moderate"), ap_r40(r.classes[0].precision[0][k3d][1]), 1e-12);
    const std::string js = eval_json(r, true, {{"0-30", r}});
    EXPECT_NE(js.find("\"Car\": {"), std::string::npos);
    EXPECT_NE(js.find(strprintf("\"3d\": {\"easy\": %.4f, \"moderate\": %.4f",
                                t.at("Car").at("3d").at("easy"), t.at("Car").at("3d").at("moderate"))),
              std::string::npos) << js;
    EXPECT_NE(js.find("\"by_range\": {"), std::string::npos);

    ApTable s, o, m;
    s["Car"]["3d"]["moderate"] = 50;
    o["Car"]["3d"]["moderate"] = 80;
    m["Car"]["3d"]["moderate"] = 65;
    m["Car"]["3d"]["easy"] = 1;  // absent from source / oracle: skipped
    const std::string rep = closed_gap_report(s, o, m);
    EXPECT_NE(rep.find("50.00 %"), std::string::npos) << rep;
    EXPECT_EQ(rep.find("easy"), std::string::npos);
    o["Car"]["3d"]["moderate"] = 50;
    EXPECT_NE(closed_gap_report(s, o, m).find("n/a"), std::string::npos);
    EXPECT_THROW(closed_gap_report(s, o, ApTable{}), lsf::Error);
}

TEST(EvalReport, SyntheticDetectorIsSeededAndSane) {
    const auto g = random_label_frame(5, 9);
    EXPECT_EQ(random_label_frame(5, 9).size(), g.size());
    const auto a = jitter_detections(g, {}, 1, 9), b = jitter_detections(g, {}, 1, 9);
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].score, b[i].score);
        EXPECT_TRUE(a[i].has_score);
        EXPECT_GE(a[i].score, 0.1);
    }
    JitterParams exact;
    exact.miss_rate = exact.fp_per_frame = exact.sigma_xz = exact.sigma_y = exact.sigma_size = 0;
    exact.sigma_yaw = exact.flip_rate = exact.sigma_px = 0;
    std::vector<std::vector<KittiObject>> gg, dd;
    for (int f = 0; f < 40; ++f) {
        gg.push_back(random_label_frame(5, f));
        dd.push_back(jitter_detections(gg.back(), exact, 1, f));
    }
    // A noise-free detector matches every box: 3-D AP = bbox AP, and > 90 with many boxes.
    const EvalResult r = evaluate_kitti(gg, dd, {});
    EXPECT_GT(ap_r40(r.classes[0].precision[0][k3d][1]), 90.0);
    EXPECT_EQ(r.classes[0].precision[0][k3d][1], r.classes[0].precision[0][kBbox][1]);
}

TEST(EvalReport, RealLabelsAgainstThemselves) {
    const std::string root = real_root();
    if (root.empty() || !fs::exists(root + "/label_2"))
        GTEST_SKIP() << "real data not found at " << root;
    std::vector<std::vector<KittiObject>> g, d;
    for (const auto& e : fs::directory_iterator(root + "/label_2")) {
        g.push_back(read_kitti_label(e.path().string()));
        std::vector<KittiObject> det;
        for (KittiObject o : g.back())
            if (o.type != "DontCare") {
                o.score = 1.0;
                o.has_score = true;
                det.push_back(o);
            }
        d.push_back(det);
    }
    const EvalResult r = evaluate_kitti(g, d, {});
    const double kMinH[3] = {40, 25, 25}, kMaxT[3] = {0.15, 0.3, 0.5};
    const int kMaxO[3] = {0, 1, 2};
    int checked = 0;
    for (const ClassResult& c : r.classes) {
        if (!c.evaluated) continue;
        for (int diff = 0; diff < 3; ++diff) {
            int n = 0;  // counted here from the rules of docs/eval.md
            for (const auto& fr : g)
                for (const auto& o : fr)
                    n += o.type == c.name && o.occluded <= kMaxO[diff] && o.truncated <= kMaxT[diff] &&
                         o.bbox[3] - o.bbox[1] > kMinH[diff];
            ASSERT_LE(n, 40);
            for (int m = 0; m < 3; ++m)
                EXPECT_NEAR(ap_r40(c.precision[0][m][diff]), n > 0 ? 100.0 * (n - 1) / 40 : 0.0, 1e-9)
                    << c.name << " diff " << diff << " metric " << m;
            ++checked;
        }
    }
    EXPECT_GE(checked, 6);
}

TEST(EvalReport, RealProjectedBoxesMatchAnnotated2dBoxes) {
    const std::string root = real_root();
    if (root.empty() || !fs::exists(root + "/label_2"))
        GTEST_SKIP() << "real data not found at " << root;
    int n = 0;
    double worst = 1;
    for (const auto& e : fs::directory_iterator(root + "/label_2")) {
        const std::string id = e.path().stem().string();
        const Calib calib = read_kitti_calib(root + "/calib/" + id + ".txt");
        for (const KittiObject& o : read_kitti_label(e.path().string())) {
            if (o.type == "DontCare" || o.truncated > 0 || o.occluded > 0) continue;
            const auto b = project_to_image_box(o.box, calib);
            worst = std::min(worst, image_box_iou(b, o.bbox));
            ++n;
        }
    }
    ASSERT_GT(n, 0);
    // Annotated 2-D boxes are drawn separately from the 3-D boxes; untruncated, unoccluded
    // objects still overlap their projection well.
    EXPECT_GT(worst, 0.7) << n << " objects";
}
