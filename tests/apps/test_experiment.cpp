// `lsf experiment` (apps/experiment/, docs/experiments.md): plan errors naming the file, line and key;
// the scheduler driven by a stub runner (order, skip of a finished run, --resume of a half-written
// one, stale evaluations, a failing command named with its log); the eval.json reader on fixture files
// of several layouts; table aggregation (mean / range over seeds, average, Closed Gap) against hand
// computations and the paper's own Closed Gap check; the figures as PNGs of the expected size and
// colours; and one tiny plan end to end through the built binary, then its resumption.
#include <cairo.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "apps/experiment/eval_reader.h"
#include "apps/experiment/plan.h"
#include "apps/experiment/plots.h"
#include "apps/experiment/report.h"
#include "apps/experiment/scheduler.h"
#include "apps/experiment/tables.h"
#include "detectors/config/config.h"
#include "lib/core/check.h"
#include "lib/io/io_util.h"
#include "tests/cli_util.h"

namespace fs = std::filesystem;
using namespace lsf::exp;

namespace {

std::string tmp_dir(const std::string& name) { return lsf::test::fresh_tmp_dir("exp_" + name); }

const std::string kFixtures = std::string(LSF_SOURCE_DIR) + "/tests/apps/fixtures/";

// Two simulated domains, a Source Only row, an LSF-like two-stage row reusing it, an Oracle row.
std::string plan_text(const std::string& extra_model = "", const std::string& extra_top = "") {
    return "NAME: t\nSEEDS: 2\nSOURCE: a\nTARGETS: [b]\nEVAL_SOURCE: true\n" + extra_top +
           "DOMAINS:\n"
           "  a: {PROFILE: kitti-like, FRAMES: 2, VAL_FRAMES: 1, SEED: 1}\n"
           "  b: {PROFILE: nuscenes-like, FRAMES: 2, VAL_FRAMES: 1, SEED: 2, DIFFICULTY: overall,\n"
           "      EVAL_SET: ['DATA_CONFIG.FOV_POINTS_ONLY=False'], VARIANTS: ['16', '16^']}\n"
           "MODELS:\n"
           "  - NAME: src\n"
           "    LABEL: Source Only\n"
           "    STAGES: [{NAME: train, CFG: cfgs/sim/second_iou_tiny.yaml, EPOCHS: 1}]\n"
           "  - NAME: ours\n"
           "    STAGES:\n"
           "      - {NAME: s1, CFG: cfgs/sim/second_iou_tiny.yaml, EPOCHS: 2, PRETRAINED: src}\n"
           "      - {NAME: s2, CFG: cfgs/sim/second_iou_tiny.yaml, EPOCHS: 1, PRETRAINED: s1, TEACHER: s1,\n"
           "         SET: ['OPTIMIZATION.LR=0.001']}\n"
           "  - NAME: oracle_b\n"
           "    ORACLE: b\n"
           "    STAGES: [{NAME: train, CFG: cfgs/sim/second_iou_tiny.yaml}]\n" +
           extra_model;
}

Plan load(const std::string& text) {
    return load_plan_string(text, "plan.yaml", ".");
}

std::string load_error(const std::string& text) {
    try {
        load(text);
    } catch (const lsf::Error& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST(ExperimentPlan, ReadsDomainsRowsAndReferences) {
    const Plan p = load(plan_text());
    EXPECT_EQ(p.seeds, 2);
    ASSERT_EQ(p.rows.size(), 3u);
    EXPECT_EQ(p.rows[0].name, "src");
    EXPECT_EQ(p.baseline, "src");
    const Row& ours = p.row("ours");
    EXPECT_EQ(ours.stages[0].pretrained.row, "src");
    EXPECT_EQ(ours.stages[0].pretrained.stage, "train");  // a row's final stage
    EXPECT_EQ(ours.stages[1].teacher.row, "ours");
    EXPECT_EQ(ours.stages[1].teacher.stage, "s1");
    EXPECT_EQ(p.row("oracle_b").train_domain, "b");
    EXPECT_EQ(p.row("oracle_b").stages[0].epochs, 20);  // NUM_EPOCHS of second_iou_tiny.yaml
    const std::vector<std::string> ev = p.eval_domains(p.row("src"));
    EXPECT_EQ(ev, (std::vector<std::string>{"a", "b", "b@16", "b@16h"}));
    EXPECT_EQ(p.eval_domains(p.row("oracle_b")), (std::vector<std::string>{"b", "b@16", "b@16h"}));
    EXPECT_TRUE(p.domain("b").variants[1].halve);
}

TEST(ExperimentPlan, ReferencedRowsComeFirst) {
    // "ours" is written before the row it starts from.
    const std::string t =
        "SOURCE: a\nTARGETS: [a]\nDOMAINS: {a: {PROFILE: kitti-like, FRAMES: 1, VAL_FRAMES: 1, SEED: 1}}\n"
        "MODELS:\n"
        "  - {NAME: ours, STAGES: [{NAME: s, CFG: cfgs/sim/second_iou_tiny.yaml, PRETRAINED: src}]}\n"
        "  - {NAME: src, STAGES: [{NAME: s, CFG: cfgs/sim/second_iou_tiny.yaml}]}\n";
    const Plan p = load(t);
    EXPECT_EQ(p.rows[0].name, "src");
    EXPECT_EQ(p.rows[1].name, "ours");
    EXPECT_EQ(p.baseline, "ours");  // the first row as written, unless BASELINE says otherwise
}

TEST(ExperimentPlan, ErrorsNameFileLineAndKey) {
    std::string e = load_error(plan_text("", "SEEDZ: 3\n"));
    EXPECT_NE(e.find("plan.yaml:6: unknown key 'SEEDZ' in the plan"), std::string::npos) << e;
    e = load_error(plan_text("    COLOR: red\n"));
    EXPECT_NE(e.find("unknown key 'COLOR' in MODELS[2]"), std::string::npos) << e;
    e = load_error(plan_text("  - {NAME: x, STAGES: [{NAME: s, CFG: cfgs/sim/no_such_config.yaml}]}\n"));
    EXPECT_NE(e.find("MODELS[3].STAGES[0].CFG 'cfgs/sim/no_such_config.yaml' not found"), std::string::npos) << e;
    e = load_error(
        plan_text("  - {NAME: x, STAGES: [{NAME: s, CFG: cfgs/sim/second_iou_tiny.yaml, TEACHER: nope}]}\n"));
    EXPECT_NE(e.find("TEACHER 'nope' is neither an earlier stage of row x nor a row"), std::string::npos) << e;
    e = load_error(plan_text("  - {NAME: x, STAGES: [{NAME: s, CFG: cfgs/sim/second_iou_tiny.yaml, SET: [LR]}]}\n"));
    EXPECT_NE(e.find("'LR' must be KEY=VALUE"), std::string::npos) << e;
    e =
        load_error(plan_text("  - {NAME: x, STAGES: [{NAME: s, CFG: cfgs/sim/second_iou_tiny.yaml, "
                             "SET: ['MODEL.NO_SUCH_KEY=1']}]}\n"));
    EXPECT_NE(e.find("row x stage s"), std::string::npos) << e;
    EXPECT_NE(e.find("NO_SUCH_KEY"), std::string::npos) << e;
    e = load_error(plan_text("  - {NAME: x, ORACLE: c, STAGES: [{NAME: s, CFG: cfgs/sim/second_iou_tiny.yaml}]}\n"));
    EXPECT_NE(e.find("ORACLE: no domain 'c'"), std::string::npos) << e;
    e = load_error(
        plan_text("  - {NAME: x, STAGES: [{NAME: s, CFG: cfgs/sim/second_iou_tiny.yaml, PRETRAINED: y}]}\n"
                  "  - {NAME: y, STAGES: [{NAME: s, CFG: cfgs/sim/second_iou_tiny.yaml, PRETRAINED: x}]}\n"));
    EXPECT_NE(e.find("cycle"), std::string::npos) << e;
    e = load_error(plan_text("  - {NAME: src, STAGES: [{NAME: s, CFG: cfgs/sim/second_iou_tiny.yaml}]}\n"));
    EXPECT_NE(e.find("row name 'src' used twice"), std::string::npos) << e;
    e = load_error("SOURCE: a\nTARGETS: [a]\nMODELS: []\nDOMAINS:\n  a: {PROFILE: kitti-like, ROOT: /tmp}\n");
    EXPECT_NE(e.find("plan.yaml:5: DOMAINS.a needs exactly one of PROFILE"), std::string::npos) << e;
    e = load_error(
        "SOURCE: a\nTARGETS: [a]\nMODELS: []\nDOMAINS:\n  a: {PROFILE: kitti-like, FRAMES: 1, VAL_FRAMES: 1,"
        " SEED: 1, VARIANTS: ['32x']}\n");
    EXPECT_NE(e.find("VARIANTS entry '32x'"), std::string::npos) << e;
    e = load_error(
        "SOURCE: a\nTARGETS: [a]\nDOMAINS: {a: {PROFILE: kitti-like, FRAMES: 0, VAL_FRAMES: 1, SEED: 1}}\n"
        "MODELS: [{NAME: r, STAGES: [{NAME: s, CFG: cfgs/sim/second_iou_tiny.yaml}]}]\n");
    EXPECT_NE(e.find("row r trains on domain a, which has FRAMES: 0"), std::string::npos) << e;
    e = load_error(plan_text("", "BASELINE: oracle_b\n"));
    EXPECT_NE(e.find("BASELINE 'oracle_b' is not a (non-Oracle) row"), std::string::npos) << e;
}

TEST(ExperimentPlan, TargetDataOfASelfTrainingStage) {
    const std::string st = "  - {NAME: st, STAGES: [{NAME: selftrain, CFG: cfgs/sim/st3d_second_iou_tiny.yaml, "
                           "PRETRAINED: src, TARGET_DATA: b}]}\n";
    const Plan p = load(plan_text(st));
    EXPECT_EQ(p.row("st").stages[0].target_data, "b");
    EXPECT_EQ(p.row("st").stages[0].epochs, 2);  // NUM_EPOCHS of st3d_second_iou_tiny.yaml
    EXPECT_TRUE(p.row("src").stages[0].target_data.empty());
    // The scheduler points DATA_CONFIG_TAR at b's folder, with b's DATA_CONFIG evaluation settings.
    RunOptions o;
    o.out = tmp_dir("target_data");
    o.lsf_bin = "lsf";
    bool found = false;
    for (const Job& j : plan_jobs(p, o)) {
        if (j.title.rfind("train st seed 0 stage selftrain", 0) != 0) continue;
        found = true;
        const std::string cmd = command_text(j.commands.at(0));
        EXPECT_NE(cmd.find("--set DATA_CONFIG_TAR.DATA_PATH=" + domain_root(p, o, "b")), std::string::npos) << cmd;
        EXPECT_NE(cmd.find("--set DATA_CONFIG_TAR.FOV_POINTS_ONLY=False"), std::string::npos) << cmd;
        EXPECT_NE(cmd.find("--data " + domain_root(p, o, "a")), std::string::npos) << cmd;
    }
    EXPECT_TRUE(found);
    EXPECT_EQ(target_data_set(p.domain("b"), "/r"),
              (std::vector<std::string>{"DATA_CONFIG_TAR.DATA_PATH=/r", "DATA_CONFIG_TAR.FOV_POINTS_ONLY=False"}));

    // Errors name the plan's line: the model list starts at line 22 of plan_text.
    std::string e = load_error(plan_text("  - {NAME: st, STAGES: [{NAME: s, CFG: cfgs/sim/st3d_second_iou_tiny.yaml, "
                                         "TARGET_DATA: c}]}\n"));
    EXPECT_NE(e.find("plan.yaml:22:"), std::string::npos) << e;
    EXPECT_NE(e.find("TARGET_DATA: no domain 'c'"), std::string::npos) << e;
    e = load_error(plan_text("  - {NAME: st, STAGES: [{NAME: s, CFG: cfgs/sim/second_iou_tiny.yaml, TARGET_DATA: b}]}\n"));
    EXPECT_NE(e.find("plan.yaml:22:"), std::string::npos) << e;
    EXPECT_NE(e.find("TARGET_DATA needs a self-training config"), std::string::npos) << e;
    e = load_error(plan_text("  - {NAME: st, STAGES: [{NAME: s, CFG: cfgs/sim/st3d_second_iou_tiny.yaml}]}\n"));
    EXPECT_NE(e.find("needs TARGET_DATA"), std::string::npos) << e;
    e = load_error(plan_text("  - {NAME: st, STAGES: [{NAME: s, CFG: cfgs/sim/st3d_second_iou_tiny.yaml, "
                             "TARGET_DATA: a}]}\n"));
    EXPECT_NE(e.find("TARGET_DATA: a is the domain row st trains on"), std::string::npos) << e;
    e = load_error(plan_text("  - {NAME: st, STAGES: [{NAME: s, CFG: cfgs/sim/st3d_second_iou_tiny.yaml, "
                             "TARGET_DATA: [b]}]}\n"));
    EXPECT_NE(e.find("plan.yaml:22:"), std::string::npos) << e;
    // The shipped Table IV plan has its two self-training rows.
    const Plan t4 = load_plan(std::string(LSF_SOURCE_DIR) + "/data/experiments/table4_st3d.yaml");
    EXPECT_EQ(t4.row("st3d").stages[0].target_data, "nuscenes");
    EXPECT_EQ(t4.row("ours_st3d").stages[0].pretrained.row, "ours");
}

// Every shipped plan (data/experiments/) loads, and every stage's config takes the stage's --set
// tokens, and the source model's config every domain's evaluation tokens, as `lsf train` and
// `lsf test` would (a typo in a plan's key or value fails here, not an hour into `make experiments`).
TEST(ExperimentPlan, ShippedPlansLoadAndTheirOverridesApply) {
    int n = 0;
    for (const auto& e : std::filesystem::directory_iterator(std::string(LSF_SOURCE_DIR) + "/data/experiments")) {
        if (e.path().extension() != ".yaml") continue;
        SCOPED_TRACE(e.path().string());
        const Plan p = load_plan(e.path().string());
        for (const Row& r : p.rows)
            for (const Stage& s : r.stages) {
                SCOPED_TRACE(r.name + "/" + s.name);
                lsf::det::DetectorConfig c = lsf::det::load_config(s.cfg);
                EXPECT_NO_THROW({
                    lsf::det::apply_overrides(c, s.set);
                    if (!s.target_data.empty())  // a self-training stage's target (TARGET_DATA)
                        lsf::det::apply_overrides(c, target_data_set(p.domain(s.target_data), "DIR"));
                    lsf::det::validate_config(c);
                });
                for (const Domain& d : p.domains) {
                    SCOPED_TRACE(d.name);
                    lsf::det::DetectorConfig t = c;
                    EXPECT_NO_THROW({
                        lsf::det::apply_overrides(t, d.eval_set);
                        lsf::det::validate_config(t);
                    });
                }
            }
        ++n;
    }
    EXPECT_GE(n, 6);
}

TEST(ExperimentPlan, CliNamesThePlanFile) {
    const std::string d = tmp_dir("cli");
    std::ofstream(d + "/bad.yaml") << plan_text("", "SEEDZ: 3\n");
    const lsf::test::CmdResult r =
        lsf::test::run_lsf("experiment --plan " + d + "/bad.yaml --out " + d + "/o --dry-run");
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find(d + "/bad.yaml:6: unknown key 'SEEDZ'"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(d + "/o"));
    fs::remove_all(d);
}

// The PV-RCNN half of Table II has its Source Only and Ours rows on the PV-RCNN configs of the
// waymo-like source, Ours' stage 1 from scratch (as the paper) and stage 2 taught by it, and Closed
// Gap from its own Source Only (every shipped plan loading: ShippedPlansLoadAndTheirOverridesApply).
TEST(ExperimentPlan, ThePvRcnnTable) {
    const Plan p = load_plan(std::string(LSF_SOURCE_DIR) + "/data/experiments/table2_pv_rcnn.yaml");
    EXPECT_EQ(p.baseline, "source_only");
    EXPECT_EQ(p.targets, (std::vector<std::string>{"nuscenes", "kitti"}));
    const Row& so = p.row("source_only");
    ASSERT_EQ(so.stages.size(), 1u);
    EXPECT_NE(so.stages[0].cfg.find("cfgs/sim_waymo/pv_rcnn.yaml"), std::string::npos) << so.stages[0].cfg;
    const Row& ours = p.row("ours");
    ASSERT_EQ(ours.stages.size(), 2u);
    EXPECT_NE(ours.stages[0].cfg.find("lsf_pv_rcnn_stage1.yaml"), std::string::npos);
    EXPECT_NE(ours.stages[1].cfg.find("lsf_pv_rcnn_stage2.yaml"), std::string::npos);
    EXPECT_TRUE(ours.stages[0].pretrained.empty());
    EXPECT_EQ(ours.stages[1].teacher.row, "ours");
    EXPECT_EQ(ours.stages[1].teacher.stage, "stage1");
    EXPECT_EQ(p.row("oracle_kitti").oracle, "kitti");
}

// ---------------- scheduler ----------------

namespace {

std::string arg_after(const Command& c, const std::string& opt) {
    for (size_t i = 0; i + 1 < c.argv.size(); ++i)
        if (c.argv[i] == opt) return c.argv[i + 1];
    return "";
}
bool has_arg(const Command& c, const std::string& a) {
    for (const std::string& x : c.argv)
        if (x == a) return true;
    return false;
}

// A runner that records the commands and makes the products the real ones would.
struct StubRunner {
    std::vector<Command> ran;
    std::string fail_on;  // sub-command name that exits 1
    int operator()(const Command& c) {
        ran.push_back(c);
        const std::string sub = c.argv.at(1);
        if (sub == fail_on) return 1;
        if (sub == "simulate" || sub == "downsample") {
            fs::create_directories(arg_after(c, "--out") + "/ImageSets");
            std::ofstream(arg_after(c, "--out") + "/ImageSets/val.txt") << "000000\n";
        } else if (sub == "train") {
            const std::string out = arg_after(c, "--out");
            fs::create_directories(out + "/ckpt");
            std::ofstream(out + "/ckpt/checkpoint_epoch_" + arg_after(c, "--epochs") + ".lsf") << "w";
        } else if (sub == "test") {
            std::ofstream(arg_after(c, "--out") + "/eval.json") << "{\"Car\": {\"bev\": {\"moderate\": 50}, \"3d\": "
                                                                   "{\"moderate\": 25}}}";
        }
        return 0;
    }
};

Runner wrap(StubRunner& s) {
    return [&s](const Command& c) { return s(c); };
}

}  // namespace

TEST(ExperimentScheduler, RunsInOrderThenSkipsWhatIsDone) {
    const std::string d = tmp_dir("sched");
    const Plan p = load(plan_text());
    RunOptions o;
    o.out = d;
    o.seeds = 2;
    o.lsf_bin = "/bin/lsf";
    std::vector<Job> jobs = plan_jobs(p, o);
    // 2 simulations + 2 variants, (1 + 2 + 1) stages x 2 seeds, (4 + 4 + 3) evaluations x 2 seeds.
    ASSERT_EQ(jobs.size(), 4u + 8u + 22u);
    StubRunner stub;
    FILE* devnull = std::fopen("/dev/null", "w");
    EXPECT_EQ(run_jobs(jobs, wrap(stub), devnull), 34);
    // simulate a (gt-database too: a training domain), simulate b (+ gt-database: the Oracle trains on
    // it), downsample b twice, then trainings, then tests.
    ASSERT_GE(stub.ran.size(), 6u);
    EXPECT_EQ(stub.ran[0].argv[1], "simulate");
    EXPECT_EQ(stub.ran[1].argv[1], "gt-database");
    EXPECT_EQ(stub.ran[4].argv[1], "downsample");
    EXPECT_EQ(arg_after(stub.ran[4], "--beams"), "16");
    EXPECT_FALSE(has_arg(stub.ran[4], "--halve"));
    EXPECT_TRUE(has_arg(stub.ran[5], "--halve"));
    const Command& s2 = stub.ran[8];  // seed 0: src train, ours s1, ours s2
    EXPECT_EQ(s2.argv[1], "train");
    EXPECT_EQ(arg_after(s2, "--teacher"), d + "/runs/ours/seed0/s1/ckpt/checkpoint_epoch_2.lsf");
    EXPECT_EQ(arg_after(s2, "--pretrained_model"), d + "/runs/ours/seed0/s1/ckpt/checkpoint_epoch_2.lsf");
    EXPECT_EQ(arg_after(s2, "--set"), "OPTIMIZATION.LR=0.001");
    EXPECT_EQ(arg_after(s2, "--seed"), "666");
    EXPECT_EQ(arg_after(stub.ran[7], "--pretrained_model"), d + "/runs/src/seed0/train/ckpt/checkpoint_epoch_1.lsf");
    EXPECT_EQ(arg_after(stub.ran[11], "--seed"), "667");  // seed 1's first training
    EXPECT_FALSE(has_arg(s2, "--resume"));
    const Command& t = stub.ran[14];
    EXPECT_EQ(t.argv[1], "test");
    EXPECT_EQ(arg_after(t, "--ckpt"), d + "/runs/src/seed0/train/ckpt/checkpoint_epoch_1.lsf");
    EXPECT_EQ(arg_after(t, "--out"), d + "/eval/src/seed0/a");
    EXPECT_EQ(arg_after(stub.ran[15], "--set"), "DATA_CONFIG.FOV_POINTS_ONLY=False");  // domain b's EVAL_SET
    EXPECT_EQ(arg_after(stub.ran[16], "--data"), d + "/data/b@16");
    EXPECT_TRUE(fs::exists(d + "/eval/src/seed0/a/experiment_done"));

    // Everything done: a second pass runs nothing.
    std::vector<Job> again = plan_jobs(p, o);
    stub.ran.clear();
    EXPECT_EQ(run_jobs(again, wrap(stub), devnull), 0);
    EXPECT_TRUE(stub.ran.empty());
    // Another EVAL_SET for domain b: its evaluations (b and its variants) run again, nothing else.
    std::string text = plan_text();
    text.replace(text.find("FOV_POINTS_ONLY=False"), 21, "FOV_POINTS_ONLY=True");
    std::vector<Job> changed = plan_jobs(load(text), o);
    int todo = 0;
    for (const Job& j : changed)
        if (!j.done) {
            ++todo;
            EXPECT_EQ(j.kind, Job::Eval) << j.title;
            EXPECT_EQ(j.domain.substr(0, 1), "b") << j.title;
        }
    EXPECT_EQ(todo, 3 * 3 * 2);  // 3 rows x (b, b@16, b@16h) x 2 seeds
    std::fclose(devnull);
    fs::remove_all(d);
}

TEST(ExperimentScheduler, FinishedRunSkippedHalfWrittenResumed) {
    const std::string d = tmp_dir("resume");
    const Plan p = load(plan_text());
    RunOptions o;
    o.out = d;
    o.seeds = 1;
    o.lsf_bin = "/bin/lsf";
    // Data finished; "src" finished by hand (checkpoint + marker); "ours/s1" killed after epoch 1 of 2.
    const std::vector<Job> fresh = plan_jobs(p, o);
    auto marker_of = [&](const std::string& folder) {
        for (const Job& j : fresh)
            if (j.folder == folder) return job_signature(j);
        return std::string("?");
    };
    for (const char* dom : {"a", "b", "b@16", "b@16h"}) {
        fs::create_directories(d + "/data/" + dom + "/ImageSets");
        std::ofstream(d + "/data/" + dom + "/ImageSets/val.txt") << "000000\n";
        std::ofstream(d + "/data/" + dom + "/experiment_done") << marker_of(d + "/data/" + dom);
    }
    fs::create_directories(d + "/runs/src/seed0/train/ckpt");
    std::ofstream(d + "/runs/src/seed0/train/ckpt/checkpoint_epoch_1.lsf") << "w";
    std::ofstream(d + "/runs/src/seed0/train/experiment_done") << marker_of(d + "/runs/src/seed0/train");
    fs::create_directories(d + "/runs/ours/seed0/s1/ckpt");
    std::ofstream(d + "/runs/ours/seed0/s1/ckpt/checkpoint_epoch_1.lsf") << "w";
    // A marker without its checkpoint is not a finished run either.
    fs::create_directories(d + "/runs/oracle_b/seed0/train");
    std::ofstream(d + "/runs/oracle_b/seed0/train/experiment_done") << "x\n";

    std::vector<Job> jobs = plan_jobs(p, o);
    StubRunner stub;
    FILE* devnull = std::fopen("/dev/null", "w");
    run_jobs(jobs, wrap(stub), devnull);
    std::vector<const Command*> trains;
    for (const Command& c : stub.ran)
        if (c.argv[1] == "train") trains.push_back(&c);
    ASSERT_EQ(trains.size(), 3u);  // ours s1, ours s2, oracle; not src
    EXPECT_EQ(arg_after(*trains[0], "--out"), d + "/runs/ours/seed0/s1");
    EXPECT_TRUE(has_arg(*trains[0], "--resume"));
    EXPECT_FALSE(has_arg(*trains[1], "--resume"));
    EXPECT_EQ(arg_after(*trains[2], "--out"), d + "/runs/oracle_b/seed0/train");
    for (const Command& c : stub.ran)
        EXPECT_NE(c.argv[1], "simulate");

    // Retraining "src" (marker gone) makes its evaluations, and the row that starts from it, stale.
    fs::remove(d + "/runs/src/seed0/train/experiment_done");
    std::vector<Job> again = plan_jobs(p, o);
    int evals_src = 0, trains_ours = 0;
    for (const Job& j : again) {
        if (j.done) continue;
        evals_src += j.kind == Job::Eval && j.row == "src";
        trains_ours += j.kind == Job::Train && j.folder.find("/ours/") != std::string::npos;
    }
    EXPECT_EQ(evals_src, 4);
    EXPECT_EQ(trains_ours, 2);
    // ...and the re-run of a folder with checkpoints continues it.
    for (const Job& j : again) {
        if (j.kind == Job::Train && j.folder.find("/src/") != std::string::npos) {
            EXPECT_TRUE(has_arg(j.commands[0], "--resume"));
        }
    }
    std::fclose(devnull);
    fs::remove_all(d);
}

TEST(ExperimentScheduler, FailingCommandNamesCommandAndLog) {
    const std::string d = tmp_dir("fail");
    const Plan p = load(plan_text());
    RunOptions o;
    o.out = d;
    o.lsf_bin = "/bin/lsf";
    std::vector<Job> jobs = plan_jobs(p, o);
    StubRunner stub;
    stub.fail_on = "train";
    FILE* devnull = std::fopen("/dev/null", "w");
    try {
        run_jobs(jobs, wrap(stub), devnull);
        FAIL() << "no error";
    } catch (const lsf::Error& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("train src seed 0 stage train (1 epochs) failed (exit code 1): /bin/lsf train --cfg "),
                  std::string::npos)
            << m;
        EXPECT_NE(m.find("log: " + d + "/runs/src/seed0/train/experiment.log"), std::string::npos) << m;
    }
    EXPECT_FALSE(fs::exists(d + "/runs/src/seed0/train/experiment_done"));
    std::fclose(devnull);
    fs::remove_all(d);
}

// ---------------- eval.json reader ----------------

TEST(ExperimentEvalReader, ReadsTheLayouts) {
    const ApValues k = read_eval_json(kFixtures + "eval_kitti.json", "Car");
    EXPECT_DOUBLE_EQ(k.get("bev", "moderate", "x"), 67.64);
    EXPECT_DOUBLE_EQ(k.get("3d", "moderate", "x"), 27.48);
    EXPECT_DOUBLE_EQ(k.get("3d", "hard", "x"), 20.0);      // not the by_range bins
    EXPECT_DOUBLE_EQ(k.get("3d", "overall", "x"), 27.48);  // falls back to moderate
    EXPECT_DOUBLE_EQ(read_eval_json(kFixtures + "eval_kitti.json", "pedestrian").get("3d", "easy", "x"), 7.0);

    const ApValues pr = read_eval_json(kFixtures + "eval_protocol.json", "Car");
    EXPECT_DOUBLE_EQ(pr.get("bev", "reported", "x"), 32.91);
    EXPECT_DOUBLE_EQ(pr.get("3d", "reported", "x"), 17.24);

    const ApValues o = read_eval_json(kFixtures + "eval_other_layout.json", "Car");  // "car", R11 entries skipped
    EXPECT_DOUBLE_EQ(o.get("bev", "overall", "x"), 61.5);
    EXPECT_DOUBLE_EQ(o.get("bev", "moderate", "x"), 60.25);
    EXPECT_DOUBLE_EQ(o.get("3d", "moderate", "x"), 30.5);
    EXPECT_DOUBLE_EQ(o.get("3d", "overall", "x"), 30.5);
    EXPECT_THROW(o.get("3d", "nonsense", "x"), lsf::Error);

    const ApValues none = read_eval_json(kFixtures + "eval_no_car.json", "Car");  // not evaluated: AP 0
    EXPECT_TRUE(none.not_evaluated);
    EXPECT_EQ(none.get("3d", "moderate", "x"), 0.0);

    try {
        read_eval_json(kFixtures + "eval_broken.json", "Car");
        FAIL() << "no error";
    } catch (const lsf::Error& e) {
        EXPECT_NE(std::string(e.what()).find("eval_broken.json:"), std::string::npos) << e.what();
    }
    EXPECT_THROW(parse_eval_json("[1, 2]", "Car", "list.json"), lsf::Error);
    EXPECT_THROW(parse_eval_json("{\"Car\": {\"bbox\": {\"easy\": 1}}}", "Car", "bbox.json"), lsf::Error);
}

// ---------------- tables ----------------

namespace {

ApValues ap(double bev, double d3) {
    ApValues a;
    a.ap["bev"]["moderate"] = bev;
    a.ap["3d"]["moderate"] = d3;
    return a;
}

}  // namespace

TEST(ExperimentTables, PaperClosedGapCheck) {
    // Waymo -> nuScenes, SECOND-IoU (LSF paper Table IV): +34.48 % / +28.70 %.
    const auto g_bev = closed_gap(39.45, 32.91, 51.88), g_3d = closed_gap(22.30, 17.24, 34.87);
    ASSERT_TRUE(g_bev && g_3d);
    EXPECT_NEAR(*g_bev, 34.48, 0.005);
    EXPECT_NEAR(*g_3d, 28.70, 0.005);
    EXPECT_FALSE(closed_gap(1, 2, 2));
}

TEST(ExperimentTables, MeanRangeAverageAndClosedGap) {
    const Plan p = load(plan_text());
    Results r;
    // src: a 60 / 50, 62 / 52; b 30 / 10, 34 / 14.  ours: a 58 / 48 both; b 40 / 20, 44 / 22.
    // oracle_b: b 70 / 50, 74 / 54.  Variants only for src seed 0.
    r[{"src", 0, "a"}] = ap(60, 50), r[{"src", 1, "a"}] = ap(62, 52);
    r[{"src", 0, "b"}] = ap(30, 10), r[{"src", 1, "b"}] = ap(34, 14);
    r[{"ours", 0, "a"}] = ap(58, 48), r[{"ours", 1, "a"}] = ap(58, 48);
    r[{"ours", 0, "b"}] = ap(40, 20), r[{"ours", 1, "b"}] = ap(44, 22);
    r[{"oracle_b", 0, "b"}] = ap(70, 50), r[{"oracle_b", 1, "b"}] = ap(74, 54);
    r[{"src", 0, "b@16"}] = ap(20, 5), r[{"src", 0, "b@16h"}] = ap(10, 2);
    const Tables t = aggregate(p, 2, r);
    EXPECT_EQ(t.columns, (std::vector<std::string>{"a", "b"}));
    ASSERT_EQ(t.rows.size(), 3u);
    const TableRow& src = t.rows[0];
    const TableRow& ours = t.rows[1];
    EXPECT_EQ(t.rows[2].name, "oracle_b");
    EXPECT_DOUBLE_EQ(src.cells.at("a").bev.mean, 61);
    EXPECT_DOUBLE_EQ(src.cells.at("a").bev.min, 60);
    EXPECT_DOUBLE_EQ(src.cells.at("a").bev.max, 62);
    EXPECT_EQ(src.cells.at("a").bev.n(), 2);
    EXPECT_DOUBLE_EQ(src.cells.at("b").d3.mean, 12);
    // Average per seed over the columns a, b: src 3D seed 0 (50 + 10) / 2 = 30, seed 1 (52 + 14) / 2 = 33.
    EXPECT_DOUBLE_EQ(src.average.d3.mean, 31.5);
    EXPECT_DOUBLE_EQ(src.average.d3.min, 30);
    EXPECT_DOUBLE_EQ(src.average.d3.max, 33);
    EXPECT_DOUBLE_EQ(ours.average.bev.mean, (49 + 51) / 2.0);
    // Closed Gap on b: BEV (42 - 32) / (72 - 32) = 25 %, 3D (21 - 12) / (52 - 12) = 22.5 %.
    ASSERT_TRUE(ours.closed_gap.count("b"));
    EXPECT_NEAR(*ours.closed_gap.at("b")[0], 25.0, 1e-9);
    EXPECT_NEAR(*ours.closed_gap.at("b")[1], 22.5, 1e-9);
    EXPECT_FALSE(ours.closed_gap.count("a"));  // no Oracle row for a
    EXPECT_NEAR(*src.closed_gap.at("b")[1], 0.0, 1e-9);
    EXPECT_EQ(t.rows[2].average.d3.n(), 0);  // an Oracle row has one domain, no average
    // Fig. 4: the first column with variants.
    EXPECT_EQ(t.fig4.domain, "b");
    EXPECT_EQ(t.fig4.x_labels, (std::vector<std::string>{"64", "16", "16^"}));
    EXPECT_EQ(src.cells.at("b@16h").d3.n(), 1);
    EXPECT_EQ(ours.cells.at("b@16").d3.n(), 0);

    const std::string md = tables_markdown(p, t);
    EXPECT_NE(md.find("| Source Only | 2 | 61.00 (60.00-62.00) | 51.00 (50.00-52.00) |"), std::string::npos) << md;
    EXPECT_NE(md.find("+25.0 % / +22.5 %"), std::string::npos) << md;
    EXPECT_NE(md.find("| oracle_b (Oracle) | 2 | - | - |"), std::string::npos) << md;
    const std::string js = tables_json(p, t);
    EXPECT_NE(js.find("\"closed_gap\": {\"b\": {\"bev\": 25, \"3d\": 22.5}}"), std::string::npos) << js;
    EXPECT_NE(js.find("{\"mean\": 31.5, \"min\": 30, \"max\": 33, \"n\": 2, \"values\": [30, 33]}"), std::string::npos)
        << js;
}

// ---------------- figures ----------------

namespace {

// Pixels of exactly colour c in a PNG read back with cairo; width / height returned.
int count_color(const std::string& path, PlotColor c, int* w, int* h) {
    cairo_surface_t* s = cairo_image_surface_create_from_png(path.c_str());
    EXPECT_EQ(cairo_surface_status(s), CAIRO_STATUS_SUCCESS) << path;
    *w = cairo_image_surface_get_width(s);
    *h = cairo_image_surface_get_height(s);
    const unsigned char* data = cairo_image_surface_get_data(s);
    const int stride = cairo_image_surface_get_stride(s);
    int n = 0;
    for (int y = 0; y < *h; ++y)
        for (int x = 0; x < *w; ++x) {
            const uint32_t px = *reinterpret_cast<const uint32_t*>(data + y * stride + 4 * x);
            n += ((px >> 16) & 255) == c.r && ((px >> 8) & 255) == c.g && (px & 255) == c.b;
        }
    cairo_surface_destroy(s);
    return n;
}

}  // namespace

TEST(ExperimentPlots, PngsOfTheExpectedSizeAndColours) {
    const std::string d = tmp_dir("plots");
    std::vector<Series> s = {{"Source Only", {60, 40, 35, 20, 10}, {58, 39, 30, 18, 9}, {62, 41, 36, 22, 12}},
                             {"Ours", {62, 58, 55, 50, 45}, {}, {}}};
    plot_lines(d + "/fig4.png", "AP_3D by beams", {"64", "32", "32^", "16", "16^"}, s, "AP_3D (%)", 800, 500);
    int w = 0, h = 0;
    const int n0 = count_color(d + "/fig4.png", series_color(0), &w, &h);
    EXPECT_EQ(w, 800);
    EXPECT_EQ(h, 500);
    // A 3 px line over 4 segments of ~130 px and 5 dots: well above 500 pixels per series.
    EXPECT_GT(n0, 500);
    EXPECT_GT(count_color(d + "/fig4.png", series_color(1), &w, &h), 500);
    EXPECT_EQ(count_color(d + "/fig4.png", series_color(2), &w, &h), 0);

    // Bars: 2 groups x 2 series. The y axis runs 0..60 (50 and 5 % headroom, rounded up to 10) over 390 px
    // (top 50, bottom 440).
    std::vector<Series> b = {{"Source Only", {50, 10}, {}, {}}, {"Ours", {48, 20}, {}, {}}};
    plot_bars(d + "/bars.png", "AP_3D", {"kitti-like", "nuscenes-like"}, b, "AP_3D (%)", 900, 500);
    const int nb0 = count_color(d + "/bars.png", series_color(0), &w, &h);
    EXPECT_EQ(w, 900);
    EXPECT_EQ(h, 500);
    // Legend swatch 16 x 14 = 224 pixels plus bars 325 + 65 px high and 133 px wide (group width
    // 338.75 px next to the legend, 80 % of it for 2 bars, 1 px gaps): about 52,000 pixels.
    EXPECT_GT(nb0, 224 + 390 * 120);
    EXPECT_LT(nb0, 224 + 390 * 140);
    EXPECT_GT(count_color(d + "/bars.png", series_color(1), &w, &h), nb0);  // Ours: 68 against 60 in total
    fs::remove_all(d);
}

// ---------------- end to end ----------------

TEST(ExperimentEndToEnd, TinyPlanRunsThenResumes) {
    const std::string d = tmp_dir("e2e");
    std::ofstream(d + "/small.yaml") << lsf::test::kSmallProfile;
    std::ofstream(d + "/plan.yaml")
        << "NAME: tiny\nSOURCE: a\nTARGETS: [b]\nEVAL_SOURCE: true\n"
           "DOMAINS:\n"
           "  a: {PROFILE: small.yaml, FRAMES: 3, VAL_FRAMES: 1, SEED: 3}\n"
           "  b: {PROFILE: small.yaml, FRAMES: 0, VAL_FRAMES: 1, SEED: 4, DIFFICULTY: overall}\n"
           "MODELS:\n"
           "  - NAME: src\n"
           "    LABEL: Source Only\n"
           "    STAGES: [{NAME: train, CFG: cfgs/sim/second_iou_tiny.yaml, EPOCHS: 1,\n"
           "              SET: ['DATA_CONFIG.DATA_AUGMENTOR.DISABLE_AUG_LIST=gt_sampling,random_world_flip,"
           "random_world_rotation,random_world_scaling']}]\n";
    const std::string cmd = "experiment --plan " + d + "/plan.yaml --out " + d + "/out --threads 2";
    const lsf::test::CmdResult dry = lsf::test::run_lsf(cmd + " --dry-run");
    ASSERT_EQ(dry.code, 0) << dry.out;
    EXPECT_NE(dry.out.find(" simulate --profile " + d + "/small.yaml --frames 3 --val-frames 1 --seed 3"),
              std::string::npos)
        << dry.out;
    EXPECT_NE(dry.out.find(" train --cfg "), std::string::npos) << dry.out;
    EXPECT_FALSE(fs::exists(d + "/out"));

    const lsf::test::CmdResult r = lsf::test::run_lsf(cmd);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("experiment: 5 job(s) run, 0 done already"), std::string::npos) << r.out;
    EXPECT_TRUE(fs::exists(d + "/out/runs/src/seed0/train/ckpt/checkpoint_epoch_1.lsf"));
    EXPECT_TRUE(fs::exists(d + "/out/eval/src/seed0/b/eval.json"));
    EXPECT_TRUE(fs::exists(d + "/out/runs/src/seed0/train/experiment.log"));
    EXPECT_TRUE(fs::exists(d + "/out/bars.png"));
    EXPECT_FALSE(fs::exists(d + "/out/fig4.png"));  // no variants
    const std::string md = lsf::read_file_text(d + "/out/tables.md");
    EXPECT_NE(md.find("| Source Only | 1 |"), std::string::npos) << md;
    const std::string js = lsf::read_file_text(d + "/out/tables.json");
    EXPECT_NE(js.find("\"columns\": [\"a\", \"b\"]"), std::string::npos) << js;

    const lsf::test::CmdResult again = lsf::test::run_lsf(cmd);
    ASSERT_EQ(again.code, 0) << again.out;
    EXPECT_NE(again.out.find("experiment: 0 job(s) run, 5 done already"), std::string::npos) << again.out;
    // --tables-only runs nothing and writes the outputs from what is there.
    fs::remove(d + "/out/tables.md");
    fs::remove(d + "/out/runs/src/seed0/train/experiment_done");  // would be retrained by a normal run
    const lsf::test::CmdResult tables = lsf::test::run_lsf(cmd + " --tables-only");
    ASSERT_EQ(tables.code, 0) << tables.out;
    EXPECT_EQ(tables.out.find("job(s) run"), std::string::npos) << tables.out;
    EXPECT_EQ(lsf::read_file_text(d + "/out/tables.md"), md);
    fs::remove_all(d);
}

TEST(ExperimentEndToEnd, FailingChildNamedWithItsLog) {
    // A real domain whose root is an empty folder: `lsf train` fails at once; the runner stops naming
    // the command and its log, and writes no marker.
    const std::string d = tmp_dir("e2e_fail");
    fs::create_directories(d + "/empty");
    std::ofstream(d + "/plan.yaml") << "SOURCE: a\nTARGETS: [a]\nDOMAINS: {a: {ROOT: empty}}\n"
                                       "MODELS: [{NAME: r, STAGES: [{NAME: s, CFG: cfgs/sim/second_iou_tiny.yaml, "
                                       "EPOCHS: 1}]}]\n";
    const lsf::test::CmdResult r = lsf::test::run_lsf("experiment --plan " + d + "/plan.yaml --out " + d + "/out");
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find("train r seed 0 stage s (1 epochs) failed (exit code 2): "), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(" train --cfg "), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("log: " + d + "/out/runs/r/seed0/s/experiment.log"), std::string::npos) << r.out;
    EXPECT_TRUE(fs::exists(d + "/out/runs/r/seed0/s/experiment.log"));
    EXPECT_FALSE(fs::exists(d + "/out/runs/r/seed0/s/experiment_done"));
    fs::remove_all(d);
}
