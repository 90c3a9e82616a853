// What the command line does with absurd values and bad geometry (the built `lsf`, LSF_BIN), on 4
// small simulated frames and the tiny SECOND-IoU config: one point with intensity 1e30 is reported
// by `lsf check` (file, byte offset, point index) and refused by `lsf train` and `lsf detect`
// (each used to say OK / exit 0); a huge learning rate ends in the divergence stop (exit 3), not
// "ProposalTargetLayer: no ROIs to sample"; a frame with no point in range is named and replaced;
// a singular calibration is named by `lsf check`, which goes on to the other errors, and refused by
// `lsf detect --calib` (which wrote all-zero locations); a directory as --ckpt is a clear error (was
// std::bad_alloc); a checkpoint holding running_var = inf is refused, so no NaN / Inf is printed.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "lib/io/io_util.h"
#include "lib/io/kitti.h"
#include "nn/checkpoint.h"
#include "tests/cli_util.h"

namespace fs = std::filesystem;
using lsf::test::CmdResult;
using lsf::test::run_lsf;

namespace {

class ReliabilityCli : public ::testing::Test {
protected:
    static std::string tmp_, sim_, ckpt_;
    static void SetUpTestSuite() {
        tmp_ = (fs::temp_directory_path() / ("lsf_test_reliability_" + std::to_string(getpid()))).string();
        fs::create_directories(tmp_);
        sim_ = tmp_ + "/sim";
        const CmdResult s = lsf::test::simulate_profile(tmp_, lsf::test::kSmallProfile, 4, 0);
        ASSERT_EQ(s.code, 0) << s.out;
        const CmdResult t = run_lsf(train_args(sim_, "good") + " --epochs 2");
        ASSERT_EQ(t.code, 0) << t.out;
        ckpt_ = tmp_ + "/good/ckpt/checkpoint_epoch_2.lsf";
    }
    static void TearDownTestSuite() { fs::remove_all(tmp_); }
    static std::string train_args(const std::string& data, const std::string& run) {
        return lsf::test::tiny_train_args(data, tmp_ + "/" + run);
    }
    // A copy of the simulated root (to break one file of it).
    static std::string copy_root(const std::string& name) {
        const std::string dst = tmp_ + "/" + name;
        fs::remove_all(dst);
        fs::copy(sim_, dst, fs::copy_options::recursive);
        return dst;
    }
    static void poison(const std::string& bin, int64_t point, int col, float v) {
        lsf::PointCloud pc = lsf::read_kitti_velodyne(bin);
        pc.point(point)[col] = v;
        lsf::write_kitti_velodyne(bin, pc);
    }
};
std::string ReliabilityCli::tmp_, ReliabilityCli::sim_, ReliabilityCli::ckpt_;

bool has(const CmdResult& r, const std::string& s) { return r.out.find(s) != std::string::npos; }

}  // namespace

TEST_F(ReliabilityCli, AbsurdIntensityIsReportedAndRefused) {
    const std::string root = copy_root("poisoned");
    const std::string bin = root + "/training/velodyne/000001.bin";
    poison(bin, 17, 3, 1e30f);
    const CmdResult c = run_lsf("check " + root + " --no-box-points");
    EXPECT_EQ(c.code, 1) << c.out;
    EXPECT_TRUE(has(c, "error: " + bin + ": byte offset 284: point 17: intensity (column 3) 1e+30 outside the "
                       "plausible range [0, 1e+06]")) << c.out;
    EXPECT_TRUE(has(c, "1 errors")) << c.out;
    EXPECT_EQ(run_lsf("check " + root + " --no-box-points --intensity-range 0,1e31").code, 0);

    const CmdResult t = run_lsf(train_args(root, "poisoned_run") + " --epochs 2");
    EXPECT_NE(t.code, 0) << t.out;
    EXPECT_TRUE(has(t, bin + ": point 17: intensity")) << t.out;
    EXPECT_FALSE(fs::exists(tmp_ + "/poisoned_run/ckpt/checkpoint_epoch_2.lsf"));
    // ON_VIOLATION drop: trains, says so once (4 loads of the frame, one warning).
    const CmdResult d = run_lsf(train_args(root, "dropped_run") + " --epochs 2"
                                " --set DATA_CONFIG.POINT_VALUE_LIMITS.ON_VIOLATION=drop");
    EXPECT_EQ(d.code, 0) << d.out;
    size_t n = 0;
    for (size_t p = d.out.find("those points dropped"); p != std::string::npos; p = d.out.find("those points dropped", p + 1)) ++n;
    EXPECT_EQ(n, 1u) << d.out;

    const CmdResult de = run_lsf("detect --ckpt " + ckpt_ + " --points " + bin);
    EXPECT_NE(de.code, 0) << de.out;
    EXPECT_TRUE(has(de, bin + ": point 17: intensity")) << de.out;
    poison(bin, 30, 0, -2e7f);
    const CmdResult dx = run_lsf("detect --ckpt " + ckpt_ + " --points " + bin + " --set "
                                 "DATA_CONFIG.POINT_VALUE_LIMITS.ON_VIOLATION=clip");
    EXPECT_EQ(dx.code, 0) << dx.out;
    EXPECT_TRUE(has(dx, "clipped into it")) << dx.out;
}

TEST_F(ReliabilityCli, HugeLearningRateExitsThroughTheDivergenceStop) {
    const CmdResult r = run_lsf(train_args(sim_, "lr100") + " --epochs 10 --set OPTIMIZATION.LR=100");
    EXPECT_EQ(r.code, 3) << r.out;
    EXPECT_TRUE(has(r, "training stopped: ")) << r.out;
    EXPECT_TRUE(has(r, "iteration ")) << r.out;
    EXPECT_FALSE(has(r, "no ROIs")) << r.out;
    EXPECT_FALSE(fs::exists(tmp_ + "/lr100/ckpt/checkpoint_epoch_1.lsf"));
}

TEST_F(ReliabilityCli, FrameWithNoPointInRangeIsNamedAndReplaced) {
    const std::string root = copy_root("empty_frame");
    const std::string bin = root + "/training/velodyne/000002.bin";
    lsf::PointCloud pc = lsf::read_kitti_velodyne(bin);
    for (int64_t i = 0; i < pc.size(); ++i) pc.point(i)[0] -= 300.f;  // all behind the sensor, out of range
    lsf::write_kitti_velodyne(bin, pc);
    const CmdResult r = run_lsf(train_args(root, "empty_run") + " --epochs 2 --batch-size 1");
    EXPECT_EQ(r.code, 0) << r.out;
    EXPECT_TRUE(has(r, "training frame 000002 (" + bin + "): no point inside POINT_CLOUD_RANGE")) << r.out;
}

TEST_F(ReliabilityCli, SingularCalibrationIsNamed) {
    const std::string root = copy_root("singular");
    const std::string calib = root + "/training/calib/000001.txt";
    std::string text = lsf::read_file_text(calib);
    const size_t at = text.find("R0_rect:"), eol = text.find('\n', at);
    text.replace(at, eol - at, "R0_rect: 0 0 0 0 0 0 0 0 0");
    std::ofstream(calib) << text;
    std::ofstream(root + "/training/label_2/000003.txt", std::ios::app) << "Car 0 0\n";
    const CmdResult c = run_lsf("check " + root + " --no-box-points");
    EXPECT_EQ(c.code, 1) << c.out;  // was 2: aborted on the first singular matrix
    EXPECT_TRUE(has(c, "error: " + calib + ": R0_rect is singular")) << c.out;
    EXPECT_TRUE(has(c, "000003.txt")) << c.out;  // the other error is still found
    EXPECT_TRUE(has(c, "2 errors")) << c.out;

    const std::string out = tmp_ + "/singular_result.txt";
    const CmdResult d = run_lsf("detect --ckpt " + ckpt_ + " --points " + sim_ + "/training/velodyne/000001.bin --calib " +
                                calib + " --out " + out);
    EXPECT_NE(d.code, 0) << d.out;
    EXPECT_TRUE(has(d, calib + ": R0_rect is singular")) << d.out;
    EXPECT_FALSE(fs::exists(out));
}

TEST_F(ReliabilityCli, DirectoryAsCheckpointIsAClearError) {
    const CmdResult r = run_lsf("detect --ckpt " + tmp_ + "/good/ckpt --points " + sim_ + "/training/velodyne/000000.bin");
    EXPECT_NE(r.code, 0) << r.out;
    EXPECT_TRUE(has(r, "is a directory, not a checkpoint file")) << r.out;
    EXPECT_FALSE(has(r, "bad_alloc")) << r.out;
}

TEST_F(ReliabilityCli, NonFiniteCheckpointIsRefusedNothingNonFiniteIsPrinted) {
    // What an older build wrote after training on a 1e30 point: BatchNorm running_var = inf.
    lsf::nn::CheckpointData d = lsf::nn::checkpoint_read(ckpt_);
    int poked = 0;
    for (auto& t : d.tensors)
        if (t.name.find("running_var") != std::string::npos && poked++ == 0)
            t.tensor.data<float>()[0] = std::numeric_limits<float>::infinity();
    ASSERT_EQ(poked > 0, true);
    const std::string bad = tmp_ + "/poisoned.lsf";
    lsf::nn::checkpoint_write(bad, d);
    const CmdResult r = run_lsf("detect --ckpt " + bad + " --points " + sim_ + "/training/velodyne/000000.bin");
    EXPECT_NE(r.code, 0) << r.out;
    EXPECT_TRUE(has(r, "non-finite value")) << r.out;
    EXPECT_FALSE(has(r, "inf ") || has(r, "nan ")) << r.out;
    // The good checkpoint prints only finite numbers.
    const CmdResult g = run_lsf("detect --ckpt " + ckpt_ + " --points " + sim_ + "/training/velodyne/000000.bin");
    ASSERT_EQ(g.code, 0) << g.out;
    std::istringstream lines(g.out);
    std::string line;
    while (std::getline(lines, line)) {
        if (line.rfind("Car ", 0) != 0) continue;
        std::istringstream f(line.substr(4));
        double v;
        while (f >> v) EXPECT_TRUE(std::isfinite(v)) << line;
    }
}
