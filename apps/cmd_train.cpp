// `lsf train`: OpenPCDet's tools/train.py on the CPU (docs/training.md). Parses the
// options (OpenPCDet's spellings --cfg_file / --batch_size / --max_ckpt_save_num / --extra_tag
// accepted too), resolves the config (+ --set), and hands over to app::run_training
// (apps/trainer.h: progress bar, RUN/train.log, RUN/metrics.csv, validation every --eval-every
// epochs) around det::train_model (checkpoints every epoch, atomic, newest K kept; exact --resume).
// Divergence (NaN / Inf / exploding loss, NaN / Inf weights; detectors/train_utils/divergence.h)
// exits with code 3 naming the last good checkpoint, which stays untouched.
#include <cstdio>
#include <ctime>
#include <filesystem>

#include "apps/cli.h"
#include "apps/trainer.h"
#include "detectors/config/config.h"
#include "detectors/train_utils/train_utils.h"
#include "lib/core/check.h"

using namespace lsf;

namespace {

const char* kTrainUsage =
    "usage: lsf train --cfg CFG [--data ROOT] [--out RUN_DIR] [--set K=V ... | --set K V K V ...]\n"
    "                 [--resume] [--epochs N] [--batch-size N] [--seed 666] [--ckpt-keep 5]\n"
    "                 [--eval-every N] [--eval-split SPLIT] [--max-iters N] [--threads N] [--no-progress]\n"
    "                 [--extra_tag T]\n"
    "  CFG: an OpenPCDet-style YAML (data/cfgs/...). ROOT: a KITTI-format root (default: the config's\n"
    "  DATA_PATH). RUN_DIR default: output/<EXP_GROUP_PATH>/<TAG>/<extra_tag>.\n"
    "  Writes RUN_DIR/ckpt/checkpoint_epoch_N.lsf (every epoch; the newest --ckpt-keep kept),\n"
    "  RUN_DIR/metrics.csv (per iteration), RUN_DIR/train.log, RUN_DIR/<TAG>.yaml and, with\n"
    "  --eval-every N, RUN_DIR/eval_metrics.csv. Exit code 3: training diverged (NaN / Inf or\n"
    "  exploding loss, NaN / Inf weights).\n"
    "  OpenPCDet spellings accepted: --cfg_file, --batch_size, --max_ckpt_save_num, --max_iters.\n";

std::string timestamp() {
    char buf[32];
    const std::time_t t = std::time(nullptr);
    std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", std::localtime(&t));
    return buf;
}

// The value of the first of `names` given (aliases), or def.
std::string alias_str(const app::Args& a, std::initializer_list<const char*> names, const std::string& def) {
    for (const char* n : names)
        if (a.has(n)) return a.str(n);
    return def;
}
long long alias_int(const app::Args& a, std::initializer_list<const char*> names, long long def) {
    for (const char* n : names)
        if (a.has(n)) return a.integer(n);
    return def;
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

// --resume bookkeeping before training: which checkpoint continues, and whether its config differs.
void log_resume(const det::DetectorConfig& cfg, const det::TrainOptions& o, app::RunLog& log) {
    if (!o.resume) return;
    const std::string last = det::latest_checkpoint(o.out_dir + "/ckpt");
    if (last.empty()) {
        log.line("--resume: no checkpoint in " + o.out_dir + "/ckpt, starting from scratch");
        return;
    }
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
                 "--eval-every", "--eval-split", "--threads"},
                {"--resume", "--no-progress", "--help"});
    if (a.has("--help")) {
        std::fputs(kTrainUsage, stdout);
        return 0;
    }
    app::set_threads(int(a.integer("--threads", 0)));
    const std::string cfg_path = alias_str(a, {"--cfg", "--cfg_file"}, "");
    LSF_CHECK(!cfg_path.empty(), "train: --cfg CFG.yaml is required (lsf train --help)");
    det::DetectorConfig cfg = det::load_config(cfg_path);
    det::apply_overrides(cfg, override_tokens(a));

    app::TrainAppOptions o;
    o.train.data_root = a.str("--data", cfg.data_config.data_path);
    o.train.out_dir = a.str("--out", det::config_output_dir(cfg, "output", a.str("--extra_tag", "default")));
    o.train.epochs = int(a.integer("--epochs", -1));
    o.train.batch_size = int(alias_int(a, {"--batch-size", "--batch_size"}, -1));
    o.train.seed = uint64_t(a.integer("--seed", 666));
    o.train.keep_last = int(alias_int(a, {"--ckpt-keep", "--max_ckpt_save_num"}, 5));
    o.train.max_iters = alias_int(a, {"--max-iters", "--max_iters"}, -1);
    o.train.resume = a.has("--resume");
    o.eval_every = int(a.integer("--eval-every", 0));
    o.eval_split = a.str("--eval-split", "");
    o.progress = !a.has("--no-progress");
    LSF_CHECK(o.train.keep_last >= 1, "train: --ckpt-keep must be >= 1 (got %d)", o.train.keep_last);
    LSF_CHECK(o.eval_every >= 0, "train: --eval-every must be >= 0 (got %d)", o.eval_every);
    // The resolved config (logged, stored in every checkpoint) carries --epochs and --batch-size.
    if (o.train.epochs > 0) cfg.optimization.num_epochs = o.train.epochs;
    if (o.train.batch_size > 0) cfg.optimization.batch_size_per_gpu = o.train.batch_size;
    det::validate_config(cfg);

    std::filesystem::create_directories(o.train.out_dir);
    app::RunLog log(o.train.out_dir + "/train.log");
    log.line(strprintf("==== lsf train %s: %s (TAG %s) on %s -> %s%s", timestamp().c_str(), cfg_path.c_str(),
                       cfg.tag.c_str(), o.train.data_root.c_str(), o.train.out_dir.c_str(),
                       o.train.resume ? " (resume)" : ""));
    log_resume(cfg, o.train, log);
    try {
        app::run_training(cfg, o, log);
    } catch (const Error& e) {
        const std::string msg = e.what();
        if (msg.find("training stopped: ") == std::string::npos) throw;  // det::DivergedError
        log.line("lsf train: " + msg);  // run_training logged it as an error too
        return 3;
    }
    return 0;
}

}  // namespace

LSF_COMMAND("train", "train a detector from an OpenPCDet-style config (tools/train.py)", run_train);
