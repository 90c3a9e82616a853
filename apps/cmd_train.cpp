// `lsf train`: OpenPCDet's tools/train.py on the CPU (docs/training.md). Parses the
// options (OpenPCDet's spellings --cfg_file / --batch_size / --max_ckpt_save_num / --extra_tag
// accepted too), resolves the config (+ --set), and hands over to app::run_training
// (apps/trainer.h: progress bar, RUN/train.log, RUN/metrics.csv, validation every --eval-every
// epochs) around det::train_model (checkpoints every epoch, atomic, newest K kept; exact --resume).
// Divergence (NaN / Inf / exploding loss, NaN / Inf weights; detectors/train_utils/divergence.h)
// exits with code 3 naming the last good checkpoint, which stays untouched.
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <filesystem>

#include "apps/cli.h"
#include "apps/trainer.h"
#include "detectors/config/config.h"
#include "detectors/dts/dts_trainer.h"
#include "detectors/lsf/lsf_trainer.h"
#include "detectors/self_training/st3d_trainer.h"
#include "detectors/train_utils/divergence.h"
#include "detectors/train_utils/train_utils.h"
#include "lib/core/check.h"
#include "lib/io/kitti_dataset.h"
#include "lib/io/run_folder.h"

using namespace lsf;

namespace {

const char* kTrainUsage =
    "usage: lsf train --cfg CFG [--data ROOT] [--out RUN_DIR] [--set K=V ... | --set K V K V ...]\n"
    "                 [--resume] [--epochs N] [--batch-size N] [--seed 666] [--ckpt-keep 5]\n"
    "                 [--eval-every N] [--eval-split SPLIT] [--max-iters N] [--threads N] [--no-progress]\n"
    "                 [--extra_tag T] [--overwrite] [--pretrained_model CKPT] [--teacher CKPT]\n"
    "                 [--precision f32|bf16]\n"
    "  CFG: an OpenPCDet-style YAML (data/cfgs/...). ROOT: a KITTI-format root (default: the config's\n"
    "  DATA_PATH). RUN_DIR default: output/<EXP_GROUP_PATH>/<TAG>/<extra_tag>.\n"
    "  Writes RUN_DIR/ckpt/checkpoint_epoch_N.lsf (every epoch; the newest --ckpt-keep kept),\n"
    "  RUN_DIR/metrics.csv (per iteration), RUN_DIR/train.log, RUN_DIR/<TAG>.yaml and, with\n"
    "  --eval-every N, RUN_DIR/eval_metrics.csv. Exit code 3: training diverged (NaN / Inf or\n"
    "  exploding loss, NaN / Inf weights).\n"
    "  RUN_DIR is locked while a run uses it. A RUN_DIR holding an earlier run's checkpoints or\n"
    "  metrics needs --resume (continue it) or --overwrite (delete them). --max-iters N ends with\n"
    "  RUN_DIR/ckpt/checkpoint_epoch_E_iter_N.lsf when N falls inside epoch E. An option given twice\n"
    "  is an error; numbers are range-checked (--epochs >= 1, --threads 1..1024, ...).\n"
    "  OpenPCDet spellings accepted: --cfg_file, --batch_size, --max_ckpt_save_num, --max_iters.\n"
    "  --pretrained_model CKPT: initial weights (non-strict; the names not loaded are logged).\n"
    "  --precision bf16 (= --set OPTIMIZATION.PRECISION bf16): the BEV backbone's training chains in bf16\n"
    "  mixed precision (f32 weights, gradients, optimizer and checkpoints; needs a CPU with AVX512_BF16).\n"
    "  A config with an LSF section trains the LSF method (docs/lsf.md): stage 1 with LSF.FCA.WEIGHT and\n"
    "  LSF.GERA.WEIGHT 0, stage 2 with --teacher CKPT (the stage-1 checkpoint) and usually\n"
    "  --pretrained_model CKPT (the same one).\n"
    "  A config with SELF_TRAIN and DATA_CONFIG_TAR runs ST3D self-training on the unlabelled target\n"
    "  (docs/self_training.md; pseudo-labels in RUN_DIR/ps_label/), usually from --pretrained_model CKPT;\n"
    "  with MODEL.EMA_MODEL_ALPHA as well it runs DTS (docs/dts.md: mean teacher, object graph alignment).\n";

std::string timestamp() {
    char buf[32];
    const std::time_t t = std::time(nullptr);
    std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", std::localtime(&t));
    return buf;
}

// --set tokens: "K=V" as they are; a bare K (OpenPCDet's `--set K V K2 V2`) takes its value, and
// any further K V pairs, from the positional arguments, in order.
std::vector<std::string> override_tokens(const app::Args& a) {
    std::vector<std::string> tokens;
    size_t next = 0;
    bool pairs = false;
    for (const std::string& s : a.all("--set")) {
        tokens.push_back(s);
        if (s.find('=') != std::string::npos) continue;
        LSF_CHECK(next < a.positional().size(), "--set %s: missing value", s.c_str());
        tokens.push_back(a.positional()[next++]);
        pairs = true;
    }
    LSF_CHECK(next == a.positional().size() || pairs, "unexpected argument '%s'", a.positional()[next].c_str());
    LSF_CHECK((a.positional().size() - next) % 2 == 0, "--set: key '%s' has no value", a.positional().back().c_str());
    for (; next < a.positional().size(); ++next) tokens.push_back(a.positional()[next]);
    return tokens;
}

// --resume bookkeeping before training: which checkpoint continues (the newest valid one: damaged
// newer ones are named and skipped), and whether its config differs.
void log_resume(const det::DetectorConfig& cfg, det::TrainOptions& o, app::RunLog& log) {
    if (!o.resume) return;
    std::vector<std::string> damaged;
    const std::string last = det::resume_checkpoint(o.out_dir + "/ckpt", &damaged);
    for (const std::string& d : damaged) log.line("warning: --resume skips the damaged checkpoint " + d);
    if (last.empty()) {
        log.line("--resume: no " + std::string(damaged.empty() ? "" : "valid ") + "checkpoint in " + o.out_dir +
                 "/ckpt, starting from scratch");
        return;
    }
    o.resume_from = last;
    log.line("--resume: continuing from " + last);
    const std::string stored = det::checkpoint_config_text(last);
    if (!stored.empty() && stored != det::config_to_yaml(cfg))
        log.line("warning: the config differs from the one stored in " + last +
                 "; continuing with the new one (the resolved config is in train.log)");
}

int run_train(int argc, char** argv) {
    app::Args a(argc, argv,
                {"--cfg", "--cfg_file", "--data", "--out", "--set", "--epochs", "--batch-size", "--batch_size",
                 "--seed", "--ckpt-keep", "--max_ckpt_save_num", "--extra_tag", "--max-iters", "--max_iters",
                 "--eval-every", "--eval-split", "--threads", "--pretrained_model", "--teacher", "--precision"},
                {"--resume", "--overwrite", "--no-progress", "--help"});
    if (a.has("--help")) {
        std::fputs(kTrainUsage, stdout);
        return 0;
    }
    app::set_threads(a);
    const std::string cfg_path = a.str(a.one_of({"--cfg", "--cfg_file"}), "");
    LSF_CHECK(!cfg_path.empty(), "train: --cfg CFG.yaml is required (lsf train --help)");
    const bool has_precision = a.has("--precision");
    const nn::Precision precision = nn::parse_precision(a.str("--precision", "f32"));
    LSF_CHECK(precision != nn::Precision::int8, "train: --precision int8 is an inference precision (lsf test, lsf detect)");
    // Every option is read (and range-checked) before the config; -1 = "not given" (the config's value).
    app::TrainAppOptions o;
    o.train.epochs = int(a.integer("--epochs", -1, 1, 1000000));
    o.train.batch_size = int(a.integer(a.one_of({"--batch-size", "--batch_size"}), -1, 1, 65536));
    o.train.seed = uint64_t(a.integer("--seed", 666, 0, INT64_MAX));
    o.train.keep_last = int(a.integer(a.one_of({"--ckpt-keep", "--max_ckpt_save_num"}), 5, 1, 1000000));
    o.train.max_iters = a.integer(a.one_of({"--max-iters", "--max_iters"}), -1, 1, INT64_MAX);
    o.train.resume = a.has("--resume");
    o.train.overwrite = a.has("--overwrite");
    LSF_CHECK(!(o.train.resume && o.train.overwrite), "train: --resume and --overwrite exclude each other");
    o.eval_every = int(a.integer("--eval-every", 0, 0, 1000000));
    o.eval_split = a.str("--eval-split", "");
    o.progress = !a.has("--no-progress");
    const std::string data = a.str("--data", ""), out = a.str("--out", ""), extra_tag = a.str("--extra_tag", "default");
    const std::vector<std::string> overrides = override_tokens(a);
    o.train.pretrained_model = a.str("--pretrained_model", "");
    const std::string teacher = a.str("--teacher", "");

    det::DetectorConfig cfg = det::load_config(cfg_path);
    det::apply_overrides(cfg, overrides);
    if (has_precision) cfg.optimization.precision = nn::precision_name(precision);
    o.train.data_root = data.empty() ? cfg.data_config.data_path : data;
    o.train.out_dir = out.empty() ? det::config_output_dir(cfg, "output", extra_tag) : out;
    // The resolved config (logged, stored in every checkpoint) carries --epochs and --batch-size.
    if (o.train.epochs > 0) cfg.optimization.num_epochs = o.train.epochs;
    if (o.train.batch_size > 0) cfg.optimization.batch_size_per_gpu = o.train.batch_size;
    det::validate_config(cfg);
    // The CPU checked once, for the precision the config resolved to, before any data is read.
    nn::require_precision(nn::parse_precision(cfg.optimization.precision),
                          "OPTIMIZATION.PRECISION " + cfg.optimization.precision + " (training)");

    // The splits exist before anything is written (a wrong name is an error, not "every frame").
    auto check_split = [&](const std::string& split, const std::string& what) {
        const std::string err = missing_split_error(o.train.data_root, split);
        LSF_CHECK(err.empty(), "train: %s: %s", what.c_str(), err.c_str());
    };
    const std::string train_key = "DATA_CONFIG.DATA_SPLIT.train", test_key = "DATA_CONFIG.DATA_SPLIT.test";
    check_split(cfg.data_config.data_split.train, det::config_origin(cfg, train_key) + ": " + train_key);
    LSF_CHECK(o.eval_split.empty() || o.eval_every > 0, "train: --eval-split needs --eval-every N (it names the "
              "split validated every N epochs)");
    if (o.eval_every > 0 && o.eval_split.empty())
        check_split(cfg.data_config.data_split.test, det::config_origin(cfg, test_key) + ": " + test_key);
    if (o.eval_every > 0 && !o.eval_split.empty()) check_split(o.eval_split, "--eval-split");

    // One run per folder at a time: held from here (train.log included) until the process ends.
    const FolderLock lock(o.train.out_dir, "train");
    app::RunLog log(o.train.out_dir + "/train.log");
    o.train.on_note = [&log](const std::string& s) { log.line(s); };
    log.line(strprintf("==== lsf train %s: %s (TAG %s) on %s -> %s%s", timestamp().c_str(), cfg_path.c_str(),
                       cfg.tag.c_str(), o.train.data_root.c_str(), o.train.out_dir.c_str(),
                       o.train.resume ? " (resume)" : ""));
    log_resume(cfg, o.train, log);
    if (!o.train.pretrained_model.empty()) {
        o.train.on_pretrained = [&log, &o](const std::vector<std::string>& skipped) {
            std::string names;
            for (size_t i = 0; i < skipped.size() && i < 20; ++i) names += (i ? ", " : "") + skipped[i];
            log.line(strprintf("--pretrained_model %s: loaded; %zu entries not loaded%s%s%s",
                               o.train.pretrained_model.c_str(), skipped.size(), skipped.empty() ? "" : ": ",
                               names.c_str(), skipped.size() > 20 ? ", ..." : ""));
        };
    }
    LSF_CHECK(cfg.lsf || teacher.empty(), "train: --teacher needs a config with an LSF section (docs/lsf.md)");
    if (cfg.lsf) {
        det::LsfTrainOptions lo;
        lo.teacher_ckpt = teacher;
        lo.log = [&log](const std::string& s) { log.line(s); };
        o.train.step = det::lsf_step_factory(lo);
        log.line(strprintf("LSF training: candidates %zu, selection %s, FCA %g (%s), GERA %g, teacher %s (%s, TEACHER_INIT %s)",
                           cfg.lsf->candidates.size(), cfg.lsf->selection.c_str(), cfg.lsf->fca.weight,
                           cfg.lsf->fca.mode.c_str(), cfg.lsf->gera.weight,
                           lo.teacher_ckpt.empty() ? "none" : lo.teacher_ckpt.c_str(), cfg.lsf->teacher.mode.c_str(),
                           cfg.lsf->teacher_init.c_str()));
    }
    if (cfg.self_train) {  // ST3D (docs/self_training.md): the target's split exists before anything starts
        const det::DataConfig& t = cfg.data_config_tar->data;
        const std::string err = missing_split_error(t.data_path, t.data_split.train);
        LSF_CHECK(err.empty(), "train: %s: DATA_CONFIG_TAR.DATA_PATH %s: %s",
                  det::config_origin(cfg, "DATA_CONFIG_TAR.DATA_PATH").c_str(), t.data_path.c_str(), err.c_str());
        det::St3dTrainOptions so;
        so.log = [&log](const std::string& s) { log.line(s); };
        o.train.step = det::st3d_step_factory(so);
    }
    if (cfg.model.mean_teacher.ema_model_alpha) {  // DTS (docs/dts.md): ST3D's sections + a mean teacher
        det::DtsTrainOptions dopt;
        dopt.log = [&log](const std::string& s) { log.line(s); };
        o.train.step = det::dts_step_factory(dopt);
        log.line(strprintf("DTS training: target %s, EMA_MODEL_ALPHA %g, SCORE_THRESH %g, source loss %s",
                           cfg.data_config_tar->data.data_path.c_str(), *cfg.model.mean_teacher.ema_model_alpha,
                           cfg.self_train->score_thresh[0], cfg.self_train->src.use_data ? "on" : "off"));
    }
    try {
        app::run_training(cfg, o, log);
    } catch (const det::DivergedError& e) {
        log.line(std::string("lsf train: ") + e.what());  // run_training logged it as an error too
        return 3;
    }
    return 0;
}

}  // namespace

LSF_COMMAND("train", "train a detector from an OpenPCDet-style config (tools/train.py)", run_train);
