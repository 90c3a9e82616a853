// `lsf train --precision bf16` / OPTIMIZATION.PRECISION bf16 end to end through the built binary
// (docs/performance.md, "bf16 training"): without the CPU feature (LSF_FORCE_NO_BF16=1) train and
// `bench detector --train-precision bf16` exit 2 naming AVX512_BF16 before reading any input; on
// 4 small simulated frames with data/cfgs/sim/second_iou_tiny.yaml a bf16 run trains (finite
// losses, the resolved config records PRECISION: bf16, checkpoints f32) and a run resumes across
// precisions (1 epoch f32, then --resume with --precision bf16, and the reverse); `lsf bench detector
// --train-precision bf16` runs its comparison.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "../cli_util.h"
#include "lib/core/cpu_features.h"
#include "lib/io/io_util.h"

namespace fs = std::filesystem;
using lsf::test::CmdResult;
using lsf::test::run_lsf;


TEST(TrainBf16Cli, WithoutTheCpuFeatureExits2) {
    setenv("LSF_FORCE_NO_BF16", "1", 1);
    const CmdResult t = run_lsf("train --cfg " + lsf::test::kTinyCfg + " --data /nonexistent --precision bf16");
    const CmdResult s =
        run_lsf("train --cfg " + lsf::test::kTinyCfg + " --data /nonexistent --set OPTIMIZATION.PRECISION=bf16");
    const CmdResult b = run_lsf("bench detector --cfg " + lsf::test::kTinyCfg + " --train-precision bf16 --reps 1");
    unsetenv("LSF_FORCE_NO_BF16");
    for (const CmdResult* r : {&t, &s, &b}) {
        EXPECT_EQ(r->code, 2) << r->out;
        EXPECT_NE(r->out.find("AVX512_BF16"), std::string::npos) << r->out;
        EXPECT_EQ(r->out.find("nonexistent"), std::string::npos) << "the CPU is checked first: " << r->out;
    }
    const CmdResult u = run_lsf("train --cfg " + lsf::test::kTinyCfg + " --data /nonexistent --precision fp16");
    EXPECT_EQ(u.code, 2) << u.out;
    EXPECT_NE(u.out.find("unknown precision 'fp16'"), std::string::npos) << u.out;
}

TEST(TrainBf16Cli, TrainsAndResumesAcrossPrecisions) {
    if (!lsf::cpu_has_avx512_bf16()) GTEST_SKIP() << "no AVX512_BF16 on this CPU: bf16 training cannot run";
    const std::string tmp = lsf::test::fresh_tmp_dir("train_bf16");
    ASSERT_EQ(lsf::test::simulate_profile(tmp, lsf::test::kSmallNoisyProfile, 4, 0).code, 0);
    const std::string data = tmp + "/sim";
    auto args = [&](const std::string& run) { return lsf::test::tiny_train_args(data, tmp + "/" + run); };
    // bf16 from the start: trains, the resolved config says so, the fused bf16 path ran.
    const CmdResult a = run_lsf(args("bf16") + " --epochs 1 --precision bf16");
    ASSERT_EQ(a.code, 0) << a.out;
    EXPECT_EQ(a.out.find("bf16 training chain not used"), std::string::npos) << a.out;
    const std::string cfg_text = lsf::read_file_text(tmp + "/bf16/second_iou_tiny.yaml");
    EXPECT_NE(cfg_text.find("PRECISION: bf16"), std::string::npos) << cfg_text;
    ASSERT_TRUE(fs::exists(tmp + "/bf16/ckpt/checkpoint_epoch_1.lsf"));
    // f32 epoch 1, then epoch 2 resumed in bf16; and bf16 epoch 1 resumed in f32.
    ASSERT_EQ(run_lsf(args("mixed") + " --epochs 1").code, 0);
    const CmdResult r1 = run_lsf(args("mixed") + " --epochs 2 --resume --precision bf16");
    ASSERT_EQ(r1.code, 0) << r1.out;
    EXPECT_TRUE(fs::exists(tmp + "/mixed/ckpt/checkpoint_epoch_2.lsf"));
    const CmdResult r2 = run_lsf(args("bf16") + " --epochs 2 --resume --precision f32");
    ASSERT_EQ(r2.code, 0) << r2.out;
    EXPECT_TRUE(fs::exists(tmp + "/bf16/ckpt/checkpoint_epoch_2.lsf"));
    EXPECT_EQ(a.out.find("path not used"), std::string::npos) << a.out;
    // The bf16 arithmetic ran: the first iteration's losses differ from the f32 run's (same seed, data).
    auto second_line = [](const std::string& path) {
        std::ifstream f(path);
        std::string l;
        std::getline(f, l), std::getline(f, l);
        return l;
    };
    const std::string l16 = second_line(tmp + "/bf16/metrics.csv"), l32 = second_line(tmp + "/mixed/metrics.csv");
    EXPECT_FALSE(l16.empty());
    EXPECT_NE(l16, l32) << "bf16 and f32 training gave the same first iteration";
    // The bf16-trained checkpoint is an ordinary f32 one: lsf test reads it.
    const CmdResult t = run_lsf("test --ckpt " + tmp + "/bf16/ckpt/checkpoint_epoch_2.lsf --data " + data +
                                " --split train --out " + tmp + "/eval --no-progress");
    EXPECT_EQ(t.code, 0) << t.out;
    // The benchmark's f32 / bf16 comparison runs and its bf16 side ran the bf16 chains.
    const CmdResult bench = run_lsf("bench detector --cfg " + lsf::test::kTinyCfg + " --data " + data +
                                    " --train-precision bf16 --reps 1");
    EXPECT_EQ(bench.code, 0) << bench.out;
    EXPECT_NE(bench.out.find("training step f32 vs bf16"), std::string::npos) << bench.out;
    EXPECT_EQ(bench.out.find("of them in bf16 0,"), std::string::npos) << bench.out;
    EXPECT_NE(bench.out.find("bf16 fallbacks to f32 0"), std::string::npos) << bench.out;
    fs::remove_all(tmp);
}
