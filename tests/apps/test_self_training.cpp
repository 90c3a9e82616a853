// End-to-end tests of ST3D self-training (`lsf train` with data/cfgs/sim/st3d_second_iou_tiny.yaml,
// detectors/self_training/) through the built binary, on small simulated source and target roots:
// a short run writes pseudo-labels that follow the score rules; the target's label files are never
// read (corrupting them leaves the run bit for bit the same, while a labelled run on them fails);
// an interrupted run resumed with --resume reloads its pseudo-labels and ends exactly as a run
// straight through, and a pseudo-label file changed in between is refused.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "detectors/self_training/pseudo_label.h"
#include "lib/io/io_util.h"
#include "tests/cli_util.h"
#include "tests/run_util.h"

namespace fs = std::filesystem;
using lsf::read_file_text;
using lsf::test::CmdResult;
using lsf::test::run_lsf;

namespace {

const std::string kSt3dCfg = std::string(LSF_SOURCE_DIR) + "/data/cfgs/sim/st3d_second_iou_tiny.yaml";

struct St3dRoots {  // built once: source (seed 7) and target (seed 8) roots and a source checkpoint
    std::string dir, source, target, source_ckpt;
};

const St3dRoots& roots() {
    static St3dRoots r = [] {
        St3dRoots x;
        x.dir = (fs::temp_directory_path() / ("lsf_st3d_" + std::to_string(::getpid()))).string();
        fs::remove_all(x.dir);
        fs::create_directories(x.dir);
        std::ofstream(x.dir + "/profile.yaml") << lsf::test::kSmallProfile;
        for (const auto& [name, seed] : {std::pair<std::string, int>{"source", 7}, {"target", 8}}) {
            const CmdResult s = run_lsf("simulate --profile " + x.dir + "/profile.yaml --frames 4 --val-frames 1 --seed " +
                                        std::to_string(seed) + " --out " + x.dir + "/" + name);
            EXPECT_EQ(s.code, 0) << s.out;
        }
        x.source = x.dir + "/source";
        x.target = x.dir + "/target";
        const CmdResult t = run_lsf(lsf::test::tiny_train_args(x.source, x.dir + "/src_run") + " --epochs 1");
        EXPECT_EQ(t.code, 0) << t.out;
        x.source_ckpt = x.dir + "/src_run/ckpt/checkpoint_epoch_1.lsf";
        return x;
    }();
    return r;
}

std::string st3d_args(const std::string& target, const std::string& out) {
    const St3dRoots& r = roots();
    return "train --cfg " + kSt3dCfg + " --data " + r.source + " --out " + out + " --no-progress --pretrained_model " +
           r.source_ckpt + " --set DATA_CONFIG_TAR.DATA_PATH=" + target;
}

}  // namespace

TEST(SelfTraining, TwoIterationsThroughTheBinary) {
    const St3dRoots& r = roots();
    const std::string run = r.dir + "/two";
    const CmdResult c = run_lsf(st3d_args(r.target, run) + " --max-iters 2");
    ASSERT_EQ(c.code, 0) << c.out;
    EXPECT_NE(c.out.find("ST3D pseudo-labels of epoch 0 ("), std::string::npos) << c.out;
    EXPECT_NE(c.out.find(") written to " + run + "/ps_label/ps_label_e0.txt"), std::string::npos) << c.out;
    EXPECT_TRUE(fs::exists(run + "/ckpt/checkpoint_epoch_1_iter_2.lsf"));
    const std::string header = lsf::split_lines(read_file_text(run + "/metrics.csv"))[0];
    for (const char* col : {"st_rpn_loss", "st_rcnn_loss_iou", "pos_ps_box", "ign_ps_box"})
        EXPECT_NE(header.find(col), std::string::npos) << header;
    // The round of epoch 0: every target training frame, the score rules of the config (0.5 / 0.3).
    const lsf::det::PseudoLabelSet s = lsf::det::read_pseudo_labels(run + "/ps_label/ps_label_e0.txt");
    EXPECT_EQ(s.epoch, 0);
    EXPECT_EQ(s.frames.size(), 4u);
    int64_t boxes = 0;
    for (const auto& [id, frame] : s.frames)
        for (const lsf::det::PseudoBox& p : frame) {
            ++boxes;
            EXPECT_GE(p.score, 0.3f);
            EXPECT_EQ(p.label, p.score >= 0.5f ? 1 : -1) << p.score;
            EXPECT_EQ(p.counter, 0);
        }
    EXPECT_GT(boxes, 0);
    // INIT_PS: epoch 0 starts from a given file instead of predicting (0 not an update epoch).
    const CmdResult init = run_lsf(st3d_args(r.target, r.dir + "/init") + " --max-iters 1 --set " +
                                   "SELF_TRAIN.UPDATE_PSEUDO_LABEL=[] --set SELF_TRAIN.UPDATE_PSEUDO_LABEL_INTERVAL=100 " +
                                   "--set SELF_TRAIN.INIT_PS=" + run + "/ps_label/ps_label_e0.txt");
    ASSERT_EQ(init.code, 0) << init.out;
    EXPECT_NE(init.out.find("from INIT_PS"), std::string::npos) << init.out;
    EXPECT_EQ(read_file_text(r.dir + "/init/ps_label/ps_label_e0.txt"), read_file_text(run + "/ps_label/ps_label_e0.txt"));
    // Source batches too (SRC.USE_DATA): their loss terms are logged under OpenPCDet's names. The
    // target batch runs first, so the first step's target loss is the target-only run's; its gradient
    // norm too when the source gradient is dropped (USE_GRAD False), not when it is added.
    auto first_row = [](const std::string& dir) {
        const std::vector<std::string> rows = lsf::split_lines(read_file_text(dir + "/metrics.csv"));
        std::vector<std::string> cells;
        size_t b = 0;
        for (size_t e; (e = rows.at(1).find(',', b)) != std::string::npos; b = e + 1)
            cells.push_back(rows[1].substr(b, e - b));
        return cells;  // epoch, iter, lr, grad_norm, seconds, st_rpn_loss_cls, ...
    };
    for (const char* grad : {"True", "False"}) {
        const std::string out = r.dir + "/src_" + grad;
        const CmdResult src = run_lsf(st3d_args(r.target, out) + " --max-iters 2 --set SELF_TRAIN.SRC.USE_DATA=True " +
                                      "--set SELF_TRAIN.SRC.USE_GRAD=" + grad + " --set SELF_TRAIN.SRC.LOSS_WEIGHT=0.5");
        ASSERT_EQ(src.code, 0) << src.out;
        const std::string h = lsf::split_lines(read_file_text(out + "/metrics.csv"))[0];
        EXPECT_NE(h.find(",st_rpn_loss,"), std::string::npos) << h;
        EXPECT_NE(h.find(",rpn_loss,"), std::string::npos) << h;
        EXPECT_EQ(first_row(out).at(5), first_row(run).at(5));  // st_rpn_loss_cls of step 0
        if (std::string(grad) == "False") EXPECT_EQ(first_row(out).at(3), first_row(run).at(3));
        else EXPECT_NE(first_row(out).at(3), first_row(run).at(3));
    }
    // A missing target split is an error before anything runs.
    const CmdResult bad = run_lsf(st3d_args(r.dir + "/nowhere", r.dir + "/bad") + " --max-iters 1");
    EXPECT_EQ(bad.code, 2) << bad.out;
    EXPECT_NE(bad.out.find("DATA_CONFIG_TAR.DATA_PATH"), std::string::npos) << bad.out;
}

TEST(SelfTraining, TargetLabelsAreNeverRead) {
    const St3dRoots& r = roots();
    // A copy of the target whose label files are garbage.
    const std::string broken = r.dir + "/target_broken";
    fs::remove_all(broken);
    fs::copy(r.target, broken, fs::copy_options::recursive);
    int n = 0;
    for (const auto& e : fs::directory_iterator(broken + "/training/label_2")) {
        std::ofstream(e.path()) << "Car not a label line\n\x01\x02 garbage\n";
        ++n;
    }
    ASSERT_GT(n, 0);
    const CmdResult a = run_lsf(st3d_args(r.target, r.dir + "/clean") + " --max-iters 6");
    const CmdResult b = run_lsf(st3d_args(broken, r.dir + "/broken") + " --max-iters 6");
    ASSERT_EQ(a.code, 0) << a.out;
    ASSERT_EQ(b.code, 0) << b.out;
    EXPECT_EQ(lsf::test::metrics_without_time(r.dir + "/clean/metrics.csv"), lsf::test::metrics_without_time(r.dir + "/broken/metrics.csv"));
    for (const char* f : {"/ps_label/ps_label_e0.txt", "/ps_label/ps_label_e1.txt"})
        EXPECT_EQ(read_file_text(r.dir + "/clean" + f), read_file_text(r.dir + "/broken" + f)) << f;
    // The corruption is real: a labelled run on the broken root fails on its labels.
    const CmdResult plain = run_lsf(lsf::test::tiny_train_args(broken, r.dir + "/plain_broken") + " --max-iters 1");
    EXPECT_NE(plain.code, 0) << plain.out;
}

TEST(SelfTraining, ResumeReloadsPseudoLabelsExactly) {
    const St3dRoots& r = roots();
    const std::string straight = r.dir + "/straight", cut = r.dir + "/cut";
    const CmdResult a = run_lsf(st3d_args(r.target, straight));  // 2 epochs x 4 frames, rounds at epoch 0 and 1
    ASSERT_EQ(a.code, 0) << a.out;
    // Stopped inside epoch 2 (after its round), then resumed: the round is reloaded, not made again.
    const CmdResult b1 = run_lsf(st3d_args(r.target, cut) + " --max-iters 6");
    ASSERT_EQ(b1.code, 0) << b1.out;
    const std::string e1 = read_file_text(cut + "/ps_label/ps_label_e1.txt");
    const CmdResult b2 = run_lsf(st3d_args(r.target, cut) + " --resume");
    ASSERT_EQ(b2.code, 0) << b2.out;
    EXPECT_NE(b2.out.find("ST3D pseudo-labels of epoch 1 reloaded from"), std::string::npos) << b2.out;
    EXPECT_EQ(read_file_text(cut + "/ps_label/ps_label_e1.txt"), e1);
    EXPECT_EQ(lsf::test::metrics_without_time(straight + "/metrics.csv"), lsf::test::metrics_without_time(cut + "/metrics.csv"));
    for (const char* f : {"/ps_label/ps_label_e0.txt", "/ps_label/ps_label_e1.txt"})
        EXPECT_EQ(read_file_text(straight + f), read_file_text(cut + f)) << f;
    EXPECT_EQ(read_file_text(straight + "/ckpt/checkpoint_epoch_2.lsf"), read_file_text(cut + "/ckpt/checkpoint_epoch_2.lsf"));

    // A round changed after the checkpoint that trained with it: --resume refuses it.
    const std::string tamper = r.dir + "/tamper";
    ASSERT_EQ(run_lsf(st3d_args(r.target, tamper) + " --max-iters 6").code, 0);
    const std::string p = tamper + "/ps_label/ps_label_e1.txt";
    std::string text = read_file_text(p);
    text += "# edited\n";
    std::ofstream(p) << text;
    const CmdResult t = run_lsf(st3d_args(r.target, tamper) + " --resume");
    EXPECT_NE(t.code, 0) << t.out;
    EXPECT_NE(t.out.find("fingerprint"), std::string::npos) << t.out;
}
