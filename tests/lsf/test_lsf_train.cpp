// LSF training through det::train_model with the LSF step (detectors/lsf/lsf_trainer.h) on a tiny
// simulated 64-beam root: the method switched off equals plain training bit for bit; stage 2
// (frozen teacher, FCA + GERA, CBS over 3 candidates) resumes exactly, selection counts, teacher
// RNG and EMA teacher included; a frozen teacher does not change; the selection and every loss
// term reach metrics.csv and the total is L_det + alpha FCA + beta GERA; the loader item's views,
// and its empty-frame replacement (as get_item's).
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "detectors/config/config.h"
#include "detectors/detector.h"
#include "detectors/lsf/lsf_data.h"
#include "detectors/lsf/lsf_trainer.h"
#include "detectors/train_utils/train_utils.h"
#include "lib/io/io_util.h"
#include "lib/io/kitti.h"
#include "lib/sim/simulator.h"
#include "nn/checkpoint.h"
#include "tests/detectors/sim_fixture.h"
#include "tests/run_util.h"

using namespace lsf;
using namespace lsf::det;
using lsf::test::checkpoint_records;
using lsf::test::metrics_without_time;
namespace fs = std::filesystem;

namespace {

// n frames (seed 23) of a 64-beam sensor (512 azimuth steps), 3-4 cars within 22 m in front; ring
// files; ImageSets/train.txt lists them all.
std::string make_root(const std::string& tag, int n) {
    sim::SimProfile p;
    p.sensor.beams = 64;
    p.sensor.points_per_beam = 512;
    p.scene.label_max_range = 22;
    p.scene.label_fov_deg = {-60, 60};
    p.scene.classes = {sim::default_class("Car")};
    p.scene.classes[0].count = {3, 4};
    return det::test::write_sim_root("train_" + tag, p, 23, n);
}

DetectorConfig tiny_iou() {
    return load_config(std::string(LSF_SOURCE_DIR) + "/data/cfgs/sim/second_iou_tiny.yaml");
}

DetectorConfig with_lsf(DetectorConfig c, std::vector<std::string> cands, const std::string& selection, double alpha,
                        double beta) {
    c.lsf = LsfConfig{};
    c.lsf->candidates = std::move(cands);
    c.lsf->selection = selection;
    c.lsf->fca.weight = alpha;
    c.lsf->gera.weight = beta;
    validate_config(c);
    return c;
}

std::vector<std::string> lines_of(const std::string& path) { return split_lines(read_file_text(path)); }

TrainOptions options(const std::string& root, const std::string& out, int epochs) {
    TrainOptions o;
    o.data_root = root;
    o.out_dir = out;
    o.epochs = epochs;
    o.batch_size = 1;
    o.keep_last = 1;
    return o;
}

class LsfTrain : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        root_ = make_root("suite", 2);
        // the teacher / warm start: 2 plain epochs of the tiny SECOND-IoU
        source_ = train_model(tiny_iou(), options(root_, root_ + "/source", 2)).last_checkpoint;
    }
    static void TearDownTestSuite() { fs::remove_all(root_); }
    static std::string root_, source_;
};
std::string LsfTrain::root_, LsfTrain::source_;

}  // namespace

TEST_F(LsfTrain, MethodOffEqualsPlainTraining) {
    const TrainResult plain = train_model(tiny_iou(), options(root_, root_ + "/plain", 2));
    TrainOptions o = options(root_, root_ + "/off", 2);
    o.step = lsf_step_factory({});
    const TrainResult off = train_model(with_lsf(tiny_iou(), {"64"}, "random", 0, 0), o);
    ASSERT_EQ(plain.iterations, 4);
    ASSERT_EQ(off.iterations, 4);
    EXPECT_EQ(plain.last_loss, off.last_loss);
    // metrics.csv: the plain columns are a prefix of the LSF ones, equal cell for cell.
    const auto a = metrics_without_time(root_ + "/plain/metrics.csv"), b = metrics_without_time(root_ + "/off/metrics.csv");
    ASSERT_EQ(a.size(), b.size());
    for (size_t r = 0; r < a.size(); ++r) {
        ASSERT_GE(b[r].size(), a[r].size());
        EXPECT_EQ(a[r], std::vector<std::string>(b[r].begin(), b[r].begin() + long(a[r].size()))) << "row " << r;
    }
    EXPECT_EQ(b[0].back(), "lsf_tie");
    // the checkpoint: every record of plain training is in the LSF one with the same bytes; the LSF
    // run adds its selection stream and counts (the config text differs by its LSF section).
    const auto pa = checkpoint_records(plain.last_checkpoint), pb = checkpoint_records(off.last_checkpoint);
    for (const auto& [name, bytes] : pa) {
        ASSERT_TRUE(pb.count(name)) << name;
        EXPECT_TRUE(pb.at(name) == bytes) << name;
    }
    EXPECT_EQ(pb.size(), pa.size() + 2);
    ASSERT_TRUE(pb.count("extra/lsf/selection_counts"));
    const Tensor counts = *nn::checkpoint_read(off.last_checkpoint).find_tensor("extra/lsf/selection_counts");
    EXPECT_EQ(counts.to_vector<int64_t>(), std::vector<int64_t>{4});
}

TEST_F(LsfTrain, StageTwoResumesExactly) {
    DetectorConfig c = with_lsf(tiny_iou(), {"64", "32", "16^"}, "confidence", 1.0, 5.0);
    c.lsf->teacher.mode = "ema";
    c.lsf->teacher.ema_momentum = 0.9;
    LsfTrainOptions lo;
    lo.teacher_ckpt = source_;
    TrainOptions o = options(root_, "", 2);
    o.pretrained_model = source_;
    o.step = lsf_step_factory(lo);
    // stopped after epoch 1's checkpoint
    const auto rec = lsf::test::expect_exact_resume(c, o, root_ + "/s2_full", root_ + "/s2_cut", 2, 4);
    for (const char* k : {"rng/lsf/selection", "rng/lsf/teacher_roi_sampler", "extra/lsf/selection_counts"})
        EXPECT_TRUE(rec.count(k)) << k;
    EXPECT_GT(std::count_if(rec.begin(), rec.end(), [](const auto& e) { return e.first.rfind("extra/lsf/teacher/", 0) == 0; }),
              10);
}

TEST_F(LsfTrain, FrozenTeacherStageTwoLogsSelectionAndTerms) {
    const DetectorConfig c = with_lsf(tiny_iou(), {"64", "32", "16^"}, "confidence", 1.0, 5.0);
    LsfStep* step = nullptr;
    std::vector<std::string> log;
    LsfTrainOptions lo;
    lo.teacher_ckpt = source_;
    lo.log = [&](const std::string& s) { log.push_back(s); };
    TrainOptions o = options(root_, root_ + "/s2_frozen", 2);
    o.pretrained_model = source_;
    const StepFactory make = lsf_step_factory(lo);
    o.step = [&](const StepContext& ctx) {
        std::unique_ptr<TrainStep> s = make(ctx);
        step = dynamic_cast<LsfStep*>(s.get());
        return s;
    };
    const auto source = checkpoint_records(source_);
    int epochs_checked = 0;
    std::vector<int64_t> counts;
    const TrainResult r = train_model(c, o, {}, [&](int, const std::string&) {
        ASSERT_NE(step, nullptr);
        counts = step->counts();
        ASSERT_TRUE(step->uses_teacher());
        for (const nn::NamedTensor& t : step->teacher()->module().state_dict()) {
            const uint8_t* p = static_cast<const uint8_t*>(t.tensor.raw());
            const std::vector<uint8_t> now(p, p + t.tensor.numel() * dtype_size(t.tensor.dtype()));
            EXPECT_TRUE(source.at("model_state/" + t.name) == now) << t.name;
        }
        ++epochs_checked;
    });
    EXPECT_EQ(epochs_checked, 2);
    // the student did train (its weights left the teacher's)
    EXPECT_FALSE(checkpoint_records(r.last_checkpoint).at("model_state/roi_head.shared_fc_layer.0.weight") ==
                 source.at("model_state/roi_head.shared_fc_layer.0.weight"));
    // metrics.csv: selection and loss terms, finite; lsf_loss = loss + FCA + 5 GERA
    const auto rows = metrics_without_time(root_ + "/s2_frozen/metrics.csv");
    ASSERT_EQ(rows.size(), 5u);
    std::map<std::string, size_t> col;
    for (size_t i = 0; i < rows[0].size(); ++i) col[rows[0][i]] = i;
    for (const char* k : {"loss", "rcnn_loss_iou", "lsf_fca", "lsf_gera", "lsf_loss", "lsf_selected", "lsf_tie",
                          "lsf_conf_64", "lsf_conf_32", "lsf_conf_16^"})
        ASSERT_TRUE(col.count(k)) << k;
    for (size_t r2 = 1; r2 < rows.size(); ++r2) {
        auto v = [&](const char* k) { return std::stod(rows[r2][col[k]]); };
        for (const auto& [name, i] : col) EXPECT_TRUE(std::isfinite(std::stod(rows[r2][i]))) << name;
        EXPECT_GT(v("lsf_fca"), 0.0);
        EXPECT_GE(v("lsf_selected"), 0.0);
        EXPECT_LT(v("lsf_selected"), 3.0);
        EXPECT_NEAR(v("lsf_loss"), v("loss") + v("lsf_fca") + 5 * v("lsf_gera"), 1e-4 * (1 + std::fabs(v("lsf_loss"))));
    }
    // train.log's per-epoch summary: the ties it reports are the lsf_tie column's; all ties warn
    std::vector<std::string> summary, warnings;
    for (const std::string& l : log) (l.find(": selected ") != std::string::npos ? summary : warnings).push_back(l);
    ASSERT_EQ(summary.size(), 2u);
    for (int e = 0; e < 2; ++e) {
        int ties = 0;
        for (size_t r2 = 1 + 2 * size_t(e); r2 < 3 + 2 * size_t(e); ++r2) ties += std::stoi(rows[r2][col["lsf_tie"]]);
        EXPECT_NE(summary[size_t(e)].find(strprintf("LSF epoch %d: selected 64 ", e + 1)), std::string::npos);
        EXPECT_NE(summary[size_t(e)].find(strprintf("; %d of 2 iterations decided by a tie", ties)), std::string::npos)
            << summary[size_t(e)];
        const bool warned = std::any_of(warnings.begin(), warnings.end(), [&](const std::string& w) {
            return w.find(strprintf("LSF epoch %d: warning: every selection was a tie", e + 1)) == 0;
        });
        EXPECT_EQ(warned, ties == 2);
    }
    int64_t total = 0;
    for (int64_t n : counts) total += n;
    EXPECT_EQ(total, 4);
}

TEST_F(LsfTrain, StageTwoWithoutTeacherIsAnError) {
    TrainOptions o = options(root_, root_ + "/no_teacher", 2);
    o.step = lsf_step_factory({});
    try {
        train_model(with_lsf(tiny_iou(), {"64", "32"}, "confidence", 1.0, 0.0), o);
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("--teacher"), std::string::npos) << e.what();
    }
}

TEST_F(LsfTrain, LoaderItemViews) {
    const DetectorConfig c = with_lsf(tiny_iou(), {"64", "32", "16^"}, "confidence", 0, 0);
    const DetectionDataset data(c, root_, true);
    const LsfItem it = lsf_item(data, 1, 7, 3, parse_candidates(c.lsf->candidates), true, true);
    ASSERT_EQ(it.candidates.size(), 3u);
    const FrameData plain = data.get_item(1, 7, 3);
    EXPECT_EQ(it.candidates[0].points, plain.points);  // '64' of a 64-beam scan = the plain item
    EXPECT_EQ(it.candidates[0].gt.boxes, plain.gt.boxes);
    // the teacher is the full scan, with the same transform and GT as the full candidate
    EXPECT_EQ(it.teacher.gt.boxes, plain.gt.boxes);
    EXPECT_EQ(it.teacher.points.size(), plain.points.size());
    // sparser views: fewer points (32: ~1/2, 16^: ~1/8), the boxes they keep are the teacher's
    const double n0 = double(plain.points.size());
    EXPECT_NEAR(double(it.candidates[1].points.size()) / n0, 0.5, 0.1);
    EXPECT_NEAR(double(it.candidates[2].points.size()) / n0, 0.125, 0.06);
    for (size_t k = 1; k < 3; ++k) {
        const auto& g = it.candidates[k].gt.boxes;
        for (size_t b = 0; b < g.size(); b += 7) {
            bool found = false;
            for (size_t t = 0; t < plain.gt.boxes.size(); t += 7)
                found = found || std::equal(g.begin() + long(b), g.begin() + long(b + 7), plain.gt.boxes.begin() + long(t));
            EXPECT_TRUE(found) << "view " << k << " box " << b / 7;
        }
    }
}

TEST(LsfData, EmptyFrameIsReplacedAsInPlainTraining) {
    const std::string root = make_root("empty", 2);
    const std::string bin = root + "/training/velodyne/000001.bin";
    PointCloud pc = read_kitti_velodyne(bin);
    for (int64_t i = 0; i < pc.size(); ++i) pc.point(i)[0] -= 300.f;  // every point behind the range
    write_kitti_velodyne(bin, pc);
    const DetectorConfig c = with_lsf(tiny_iou(), {"64", "32", "16^"}, "random", 0, 0);
    const DetectionDataset data(c, root, true);
    ::testing::internal::CaptureStderr();
    const LsfItem it = lsf_item(data, 1, 5, 0, parse_candidates(c.lsf->candidates), true, true);
    const std::string err = ::testing::internal::GetCapturedStderr();
    for (const FrameData& f : it.candidates) EXPECT_GT(f.voxels.num_voxels, 0);  // frame 000000's views
    EXPECT_GT(it.teacher.voxels.num_voxels, 0);
    EXPECT_NE(err.find("training frame 000001"), std::string::npos) << err;
    // One full candidate without a teacher: get_item's item bit for bit, the replacement included.
    const LsfItem one = lsf_item(data, 1, 5, 0, parse_candidates({"64"}), true, false);
    const FrameData plain = data.get_item(1, 5, 0);
    EXPECT_GT(plain.voxels.num_voxels, 0);
    EXPECT_EQ(one.candidates.at(0).points, plain.points);
    EXPECT_EQ(one.candidates.at(0).voxels.coords, plain.voxels.coords);
    fs::remove_all(root);
}

TEST_F(LsfTrain, PretrainedModelLoadsNonStrictAndReportsTheRest) {
    // same architecture: nothing skipped, and the first step starts from the checkpoint's weights
    std::vector<std::string> skipped{"unset"};
    TrainOptions o = options(root_, root_ + "/pre_same", 2);
    o.max_iters = 1;
    o.pretrained_model = source_;
    o.on_pretrained = [&](const std::vector<std::string>& s) { skipped = s; };
    train_model(tiny_iou(), o);
    EXPECT_TRUE(skipped.empty());
    TrainOptions scratch = options(root_, root_ + "/pre_none", 2);
    scratch.max_iters = 1;
    train_model(tiny_iou(), scratch);
    EXPECT_NE(lines_of(root_ + "/pre_same/metrics.csv").at(1), lines_of(root_ + "/pre_none/metrics.csv").at(1));
    // a narrower ROI head: its shared layers are not loaded and are named
    DetectorConfig narrow = tiny_iou();
    apply_overrides(narrow, {"MODEL.ROI_HEAD.SHARED_FC=32,32"});
    o.out_dir = root_ + "/pre_narrow";
    train_model(narrow, o);
    ASSERT_FALSE(skipped.empty());
    EXPECT_TRUE(std::any_of(skipped.begin(), skipped.end(),
                            [](const std::string& s) { return s.find("shared_fc_layer") != std::string::npos; }));
    EXPECT_FALSE(std::any_of(skipped.begin(), skipped.end(),
                             [](const std::string& s) { return s.find("backbone_2d") != std::string::npos; }));
}
