// `lsf experiment`: the runner of the cross-sensor experiments (LSF paper Tables II-IV and Fig. 4;
// ST3D's protocol and Closed Gap): reads a plan (data/experiments/*.yaml), runs what is missing of it
// as `lsf simulate / gt-database / downsample / train / test` child processes, resumably, and writes
// the tables and figures (docs/experiments.md). Code: apps/experiment/.
#include <cstdio>
#include <filesystem>

#include "apps/cli.h"
#include "apps/experiment/plan.h"
#include "apps/experiment/report.h"
#include "apps/experiment/scheduler.h"
#include "apps/experiment/spawn.h"
#include "lib/core/check.h"
#include "lib/io/run_folder.h"

using namespace lsf;

namespace {

const char* kUsage =
    "usage: lsf experiment --plan PLAN.yaml --out DIR [--seeds N] [--dry-run] [--tables-only] [--threads N]\n"
    "  Runs the plan's missing work (simulated domains, beam-downsampled variants, every training stage\n"
    "  of every row and seed, every evaluation) as `lsf` sub-commands, then writes DIR/tables.md,\n"
    "  DIR/tables.json, DIR/bars.png and (with VARIANTS) DIR/fig4.png. Finished runs are skipped, an\n"
    "  interrupted training continues with --resume. Layout: DIR/data/DOMAIN, DIR/runs/ROW/seedS/STAGE,\n"
    "  DIR/eval/ROW/seedS/DOMAIN/eval.json; each command's output is streamed and kept in its folder's\n"
    "  experiment.log (data: DIR/logs/). --seeds N: seeds 0..N-1 (default: the plan's SEEDS).\n"
    "  --dry-run: print the commands that would run. --tables-only: no commands, tables from what is\n"
    "  there. --threads N is passed to every command. Plan format: docs/experiments.md.\n";

int run_experiment(int argc, char** argv) {
    app::Args a(argc, argv, {"--plan", "--out", "--seeds", "--threads"}, {"--dry-run", "--tables-only", "--help"});
    if (a.has("--help")) {
        std::fputs(kUsage, stdout);
        return 0;
    }
    LSF_CHECK(a.positional().empty(), "experiment: unexpected argument '%s'", a.positional()[0].c_str());
    const std::string plan_path = a.str("--plan"), out = a.str("--out");
    const int seeds = int(a.integer("--seeds", 0, 1, 100));
    const int threads = int(a.integer("--threads", 0, 1, app::kMaxThreads));
    LSF_CHECK(!(a.has("--dry-run") && a.has("--tables-only")),
              "experiment: --dry-run and --tables-only exclude "
              "each other");
    const exp::Plan plan = exp::load_plan(plan_path);
    exp::RunOptions o;
    o.out = out;
    o.seeds = seeds > 0 ? seeds : plan.seeds;
    o.lsf_bin = exp::self_exe();
    o.threads = threads;
    std::vector<exp::Job> jobs = exp::plan_jobs(plan, o);
    if (a.has("--dry-run")) {
        exp::print_jobs(jobs, stdout);
        return 0;
    }
    std::filesystem::create_directories(out);
    const FolderLock lock(out, "lsf experiment");  // one runner per experiment folder
    if (!a.has("--tables-only")) {
        const int ran = exp::run_jobs(jobs, exp::spawn_and_wait, stdout);
        std::printf("experiment: %d job(s) run, %zu done already\n", ran, jobs.size() - size_t(ran));
    }
    const exp::Results res = exp::collect_results(plan, o);
    const exp::Tables t = exp::write_reports(plan, o, res);
    std::printf("%s\n", exp::tables_markdown(plan, t).c_str());
    std::printf("experiment: %s/tables.md, %s/tables.json, %s/bars.png%s\n", out.c_str(), out.c_str(), out.c_str(),
                t.fig4.domain.empty() ? "" : (", " + out + "/fig4.png").c_str());
    return 0;
}

}  // namespace

LSF_COMMAND("experiment", "run a cross-sensor experiment plan: trainings, evaluations, tables, figures",
            run_experiment);
