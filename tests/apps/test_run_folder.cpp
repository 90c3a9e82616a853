// Run folders, splits and the command line through the built `lsf` (LSF_BIN): two trainings into
// one folder (the second fails at once naming the first's PID), a fresh run refusing an earlier
// run's folder (--overwrite, --resume), the checkpoint --max-iters leaves inside an epoch and the
// exact resume from it, resume after a simulated kill -9 (duplicated metrics rows, a stale
// NAME.tmp.PID, a damaged newest checkpoint), outputs refused when they are inputs by file
// identity; split names without their ImageSets file; repeated, truncated and out-of-range options.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "lib/io/io_util.h"
#include "tests/cli_util.h"

namespace fs = std::filesystem;

namespace {

using lsf::read_file_text;
using lsf::test::CmdResult;
using lsf::test::kNoAug;
using lsf::test::kTinyCfg;
using lsf::test::run_lsf;

// 3 training frames (3 iterations per epoch at batch 1) and 1 validation frame.
class RunFolder : public ::testing::Test {
protected:
    static std::string tmp_, data_;
    static void SetUpTestSuite() {
        tmp_ = (fs::temp_directory_path() / ("lsf_test_run_folder_" + std::to_string(getpid()))).string();
        fs::create_directories(tmp_);
        data_ = tmp_ + "/sim";
        const CmdResult r = lsf::test::simulate_profile(tmp_, lsf::test::kSmallProfile, 3, 1);
        ASSERT_EQ(r.code, 0) << r.out;
    }
    static void TearDownTestSuite() { fs::remove_all(tmp_); }
    static std::string train(const std::string& run, const std::string& more = "") {
        return lsf::test::tiny_train_args(data_, tmp_ + "/" + run) + " " + more;
    }
    static std::string ckpt(const std::string& run, const std::string& name) {
        return tmp_ + "/" + run + "/ckpt/" + name;
    }
};
std::string RunFolder::tmp_, RunFolder::data_;

// metrics.csv: the (epoch, iter) cells and the loss column, row by row.
struct Metrics {
    std::vector<std::string> keys;  // "epoch,iter"
    std::vector<std::string> loss;
};
Metrics metrics(const std::string& path) {
    Metrics m;
    std::ifstream f(path);
    std::string line;
    std::getline(f, line);
    int loss_col = -1, k = 0;
    std::string cell;
    for (std::stringstream hs(line); std::getline(hs, cell, ','); ++k)
        if (cell == "loss") loss_col = k;
    while (std::getline(f, line)) {
        std::stringstream ls(line);
        std::vector<std::string> cells;
        while (std::getline(ls, cell, ',')) cells.push_back(cell);
        if (cells.size() < 2 || loss_col < 0 || size_t(loss_col) >= cells.size()) continue;
        m.keys.push_back(cells[0] + "," + cells[1]);
        m.loss.push_back(cells[size_t(loss_col)]);
    }
    return m;
}

TEST_F(RunFolder, SecondTrainingIntoTheSameFolderFailsAtOnceNamingThePid) {
    const std::string cmd = std::string(LSF_BIN) + " " + train("locked", "--epochs 3") + " > " + tmp_ +
                            "/first.txt 2>&1";
    const pid_t first = fork();
    ASSERT_GE(first, 0);
    if (first == 0) {
        execl("/bin/sh", "sh", "-c", cmd.c_str(), (char*)nullptr);
        _exit(127);
    }
    // The first run holds the lock from before it opens train.log.
    for (int i = 0; i < 600 && !fs::exists(tmp_ + "/locked/train.log"); ++i) usleep(50000);
    const CmdResult second = run_lsf(train("locked", "--epochs 3"));
    int status = 0;
    waitpid(first, &status, 0);
    EXPECT_EQ(second.code, 2) << second.out;
    EXPECT_NE(second.out.find("in use by another process (PID "), std::string::npos) << second.out;
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << read_file_text(tmp_ + "/first.txt");
    const Metrics m = metrics(tmp_ + "/locked/metrics.csv");
    EXPECT_EQ(m.keys.size(), 9u);  // 3 epochs x 3 iterations, once each
    EXPECT_EQ(std::set<std::string>(m.keys.begin(), m.keys.end()).size(), 9u);
    EXPECT_TRUE(fs::exists(ckpt("locked", "checkpoint_epoch_3.lsf")));
}

TEST_F(RunFolder, FreshRunRefusesAnEarlierRunUnlessOverwriteOrResume) {
    ASSERT_EQ(run_lsf(train("fresh", "--epochs 1")).code, 0);
    const std::string before = read_file_text(ckpt("fresh", "checkpoint_epoch_1.lsf"));
    const CmdResult again = run_lsf(train("fresh", "--epochs 2"));
    EXPECT_EQ(again.code, 2) << again.out;
    EXPECT_NE(again.out.find("holds an earlier run"), std::string::npos) << again.out;
    EXPECT_NE(again.out.find("--overwrite"), std::string::npos) << again.out;
    EXPECT_TRUE(before == read_file_text(ckpt("fresh", "checkpoint_epoch_1.lsf")));  // untouched
    EXPECT_EQ(metrics(tmp_ + "/fresh/metrics.csv").keys.size(), 3u);
    EXPECT_NE(run_lsf(train("fresh", "--epochs 1 --resume --overwrite")).code, 0);
    // --overwrite: the earlier checkpoints go, a new run starts
    const CmdResult over = run_lsf(train("fresh", "--epochs 1 --overwrite --seed 5"));
    ASSERT_EQ(over.code, 0) << over.out;
    EXPECT_FALSE(before == read_file_text(ckpt("fresh", "checkpoint_epoch_1.lsf")));
    EXPECT_EQ(metrics(tmp_ + "/fresh/metrics.csv").keys.size(), 3u);
}

TEST_F(RunFolder, MaxItersLeavesACheckpointAndResumeFromItIsExact) {
    ASSERT_EQ(run_lsf(train("straight", "--epochs 2")).code, 0);
    const CmdResult cut = run_lsf(train("cut", "--epochs 2 --max-iters 4"));  // one step into epoch 2
    ASSERT_EQ(cut.code, 0) << cut.out;
    EXPECT_TRUE(fs::exists(ckpt("cut", "checkpoint_epoch_2_iter_4.lsf"))) << cut.out;
    const CmdResult b = run_lsf(train("cut", "--epochs 2 --resume"));
    ASSERT_EQ(b.code, 0) << b.out;
    EXPECT_NE(b.out.find("continuing from " + ckpt("cut", "checkpoint_epoch_2_iter_4.lsf")), std::string::npos) << b.out;
    const std::string s = read_file_text(ckpt("straight", "checkpoint_epoch_2.lsf"));
    ASSERT_GT(s.size(), 1000u);
    EXPECT_TRUE(s == read_file_text(ckpt("cut", "checkpoint_epoch_2.lsf")));  // every byte
    EXPECT_FALSE(fs::exists(ckpt("cut", "checkpoint_epoch_2_iter_4.lsf")));  // superseded
    EXPECT_EQ(metrics(tmp_ + "/cut/metrics.csv").loss, metrics(tmp_ + "/straight/metrics.csv").loss);
}

TEST_F(RunFolder, ResumeAfterAKillTrimsMetricsCleansTempFilesAndSkipsADamagedCheckpoint) {
    ASSERT_EQ(run_lsf(train("straight2", "--epochs 2")).code, 0);
    ASSERT_EQ(run_lsf(train("killed", "--epochs 2 --max-iters 3")).code, 0);  // checkpoint_epoch_1
    const std::string good = read_file_text(ckpt("killed", "checkpoint_epoch_1.lsf"));
    // What kill -9 during epoch 2 leaves: rows of iterations 3 and 4 logged after the last
    // checkpoint, a half-written checkpoint of a dead writer, and (here) a damaged newer checkpoint.
    std::ofstream(tmp_ + "/killed/metrics.csv", std::ios::app) << "2,3,0.001,1,1,9,9,9,9,9\n2,4,0.001,1,1,9,9,9,9,9\n";
    const std::string stale = ckpt("killed", "checkpoint_epoch_2.lsf.tmp.999999999");
    std::ofstream(stale) << "half";
    const std::string live = ckpt("killed", "checkpoint_epoch_2.lsf.tmp." + std::to_string(getpid()));
    std::ofstream(live) << "a live writer's";
    std::ofstream(ckpt("killed", "checkpoint_epoch_2_iter_5.lsf"), std::ios::binary) << good.substr(0, good.size() / 2);
    const CmdResult r = run_lsf(train("killed", "--epochs 2 --resume"));
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("skips the damaged checkpoint " + ckpt("killed", "checkpoint_epoch_2_iter_5.lsf")),
              std::string::npos) << r.out;
    EXPECT_NE(r.out.find("continuing from " + ckpt("killed", "checkpoint_epoch_1.lsf")), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(stale));
    EXPECT_TRUE(fs::exists(live));  // its PID is alive
    const Metrics m = metrics(tmp_ + "/killed/metrics.csv"), s = metrics(tmp_ + "/straight2/metrics.csv");
    EXPECT_EQ(m.keys, s.keys);  // (epoch, iter) once each
    EXPECT_EQ(m.loss, s.loss);
    EXPECT_TRUE(read_file_text(ckpt("straight2", "checkpoint_epoch_2.lsf")) ==
                read_file_text(ckpt("killed", "checkpoint_epoch_2.lsf")));
}

TEST_F(RunFolder, OutputsThatAreInputsAreRefusedByFileIdentity) {
    // downsample into its own input, spelled differently or through a symlink
    fs::create_directory_symlink(data_, tmp_ + "/sim_link");
    const std::string before = read_file_text(data_ + "/training/velodyne/000000.bin");
    for (const std::string& out : {data_ + "/", data_ + "/.", tmp_ + "/sim_link", tmp_ + "/../" +
                                   fs::path(tmp_).filename().string() + "/sim"}) {
        const CmdResult r = run_lsf("downsample --in " + data_ + " --beams 16 --out " + out);
        EXPECT_EQ(r.code, 2) << out << "\n" << r.out;
        EXPECT_NE(r.out.find("is the input"), std::string::npos) << r.out;
    }
    EXPECT_TRUE(before == read_file_text(data_ + "/training/velodyne/000000.bin"));
    // gt-database --out onto a point file
    CmdResult r = run_lsf("gt-database " + data_ + " --out " + tmp_ + "/sim_link/training/velodyne/000001.bin");
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find("is the input"), std::string::npos) << r.out;
    // lsf test whose result folder is the label folder
    ASSERT_EQ(run_lsf(train("for_test", "--epochs 1")).code, 0);
    fs::create_directories(tmp_ + "/res/final_result");
    fs::create_directory_symlink(data_ + "/training/label_2", tmp_ + "/res/final_result/data");
    const std::string labels = read_file_text(data_ + "/training/label_2/000000.txt");
    r = run_lsf("test --ckpt " + ckpt("for_test", "checkpoint_epoch_1.lsf") + " --data " + data_ +
                " --split train --no-progress --out " + tmp_ + "/res");
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find("is the input"), std::string::npos) << r.out;
    EXPECT_TRUE(labels == read_file_text(data_ + "/training/label_2/000000.txt"));
}

// A split name without its ImageSets file is an error naming the file, never "every frame".
TEST_F(RunFolder, UnknownSplitNamesAreErrors) {
    ASSERT_EQ(run_lsf(train("splits", "--epochs 1")).code, 0);
    const std::string c = ckpt("splits", "checkpoint_epoch_1.lsf");
    CmdResult r = run_lsf("test --ckpt " + c + " --data " + data_ + " --split nosuchsplit --no-progress --out " + tmp_ +
                          "/t1");
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find(data_ + "/ImageSets/nosuchsplit.txt"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("splits here: train, val"), std::string::npos) << r.out;
    r = run_lsf("gt-database " + data_ + " --split trian");
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find(data_ + "/ImageSets/trian.txt"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(data_ + "/lsf_gt_database_trian.bin"));
    // lsf train: --eval-split and DATA_SPLIT are checked before anything is written
    r = run_lsf(train("bad_eval", "--epochs 1 --eval-every 1 --eval-split vall"));
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find("--eval-split: split 'vall'"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(tmp_ + "/bad_eval"));
    r = run_lsf(train("bad_train", "--epochs 1 --set DATA_CONFIG.DATA_SPLIT.train=trian"));
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find("--set DATA_CONFIG.DATA_SPLIT.train=trian"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("ImageSets/trian.txt"), std::string::npos) << r.out;
    r = run_lsf(train("lonely_eval", "--epochs 1 --eval-split val"));  // would be ignored without --eval-every
    EXPECT_EQ(r.code, 2) << r.out;
    // a root without ImageSets/train.txt: no silent "every frame" (validation included)
    fs::create_directories(tmp_ + "/no_train/ImageSets");
    fs::create_directory_symlink(data_ + "/training", tmp_ + "/no_train/training");
    fs::copy_file(data_ + "/ImageSets/val.txt", tmp_ + "/no_train/ImageSets/val.txt");
    r = run_lsf("train --cfg " + kTinyCfg + " --data " + tmp_ + "/no_train --out " + tmp_ + "/no_train_run --epochs 1" +
                kNoAug);
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find(tmp_ + "/no_train/ImageSets/train.txt"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("DATA_CONFIG.DATA_SPLIT.train"), std::string::npos) << r.out;
    // 'all' asks for every frame explicitly
    r = run_lsf("test --ckpt " + c + " --data " + data_ + " --split all --no-eval --no-progress --out " + tmp_ + "/t2");
    EXPECT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("4 frames"), std::string::npos) << r.out;
}

// Nothing typed is ignored: repeated single-valued options, two spellings of one option,
// truncating or trailing-garbage integers and out-of-range numbers are errors naming the option.
TEST(CommandLine, RepeatedTruncatedAndOutOfRangeOptionsAreErrors) {
    const std::string t = "train --cfg " + kTinyCfg + " --data /nonexistent --out /nonexistent/run ";
    struct Case {
        std::string args, expect;
    };
    const std::vector<Case> cases = {
        {t + "--epochs 4294967297", "--epochs expects an integer in [1, "},  // was 1 epoch (int truncation)
        {t + "--epochs 99999999999999999999", "--epochs expects an integer"},  // overflows long long
        {t + "--epochs 4 --epochs 5", "--epochs given 2 times ('4', '5')"},    // was: the first kept
        {t + "--epochs=4 --epochs 4", "--epochs given 2 times"},
        {t + "--epochs 0", "--epochs expects an integer in [1, "},
        {t + "--epochs 3x", "--epochs expects an integer"},
        {t + "--epochs ' 3'", "--epochs expects an integer"},
        {t + "--epochs 2.0", "--epochs expects an integer"},
        {t + "--batch-size 0", "--batch-size expects an integer in [1, "},
        {t + "--batch-size 2 --batch_size 3", "--batch-size and --batch_size are the same option"},
        {t + "--threads 0", "--threads expects an integer in [1, 1024]"},
        {t + "--threads 2000", "--threads expects an integer in [1, 1024]"},
        {t + "--seed -1", "--seed expects an integer in [0, "},
        {t + "--ckpt-keep 0", "--ckpt-keep expects an integer in [1, "},
        {t + "--max-iters 0", "--max-iters expects an integer in [1, "},
        {t + "--eval-every -1", "--eval-every expects an integer in [0, "},
        {t + "--cfg " + kTinyCfg, "--cfg given 2 times"},
        {t + "--out /tmp/a", "--out given 2 times"},
        {"simulate --profile kitti-like --frames 1e3 --seed 1 --out /nonexistent", "--frames expects an integer"},
        {"simulate --profile kitti-like --frames 2 --seed 1 --seed 2 --out /nonexistent", "--seed given 2 times"},
        {"test --ckpt /nonexistent --render 99999999999999999999", "--render expects an integer"},
        {"test --ckpt /nonexistent --render-score 1.5", "--render-score expects a number in [0, 1]"},
        {"test --ckpt /nonexistent --render-score nan", "--render-score expects a number"},
        {"render --points /nonexistent --out /nonexistent.png --resolution 0", "--resolution expects a number in (0, "},
        {"downsample --in /nonexistent --out /nonexistent2 --beams 300", "--beams expects an integer in [1, 128]"},
        {"check /nonexistent --dim 2", "--dim expects an integer in [3, 64]"},
        {"eval --labels /a --results /b --threads -3", "--threads expects an integer in [1, 1024]"},
    };
    for (const Case& c : cases) {
        const CmdResult r = run_lsf(c.args);
        EXPECT_EQ(r.code, 2) << c.args << "\n" << r.out;
        EXPECT_NE(r.out.find(c.expect), std::string::npos) << c.args << "\n" << r.out;
    }
    // LSF_NUM_THREADS is read as strictly (atoi read "abc" as 0: the default, silently)
    setenv("LSF_NUM_THREADS", "abc", 1);
    const CmdResult r = run_lsf("simulate --profile kitti-like --frames 1 --seed 1 --out /nonexistent/x");
    unsetenv("LSF_NUM_THREADS");
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find("LSF_NUM_THREADS must be an integer in [1, 1024], got 'abc'"), std::string::npos) << r.out;
}

}  // namespace
