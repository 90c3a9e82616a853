// The work of a plan as a list of jobs, each one or more `lsf` sub-commands (simulate + gt-database,
// downsample, train, test), in dependency order, with its folder, its product (dataset, final
// checkpoint, eval.json) and a done marker written atomically once the product is there. What is done
// is skipped; an interrupted training is continued with `lsf train --resume`. The command runner is
// injected, so the tests drive the scheduler with a stub (docs/experiments.md).
//   DIR/data/DOMAIN                     simulated domains and downsampled variants (DOMAIN@32h = 32^)
//   DIR/runs/ROW/seedS/STAGE            one `lsf train` run folder per stage
//   DIR/eval/ROW/seedS/DOMAIN/eval.json one `lsf test` per evaluated domain
#pragma once
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "apps/experiment/plan.h"

namespace lsf::exp {

struct Command {
    std::vector<std::string> argv;  // argv[0] = the lsf binary
    std::string log;                // where its stdout + stderr go (besides being streamed)
};
// Runs one command to completion; returns its exit code (128 + signal when killed).
using Runner = std::function<int(const Command&)>;

// Shell-quoted text of a command (for --dry-run and errors only; commands never pass through a shell).
std::string command_text(const Command& c);

struct Job {
    enum Kind { Data, Train, Eval } kind = Data;
    std::string title;              // "train source_only seed 0 stage train"
    std::vector<Command> commands;  // run in order
    std::string folder;             // created before the first command
    std::string product;            // must exist after the commands: dataset marker file, checkpoint, eval.json
    std::string marker;             // written (atomically) when the job has finished
    std::string input;              // the checkpoint an evaluation reads ("" otherwise)
    bool done = false;  // marker (matching job_signature) and product present (Eval: newer than `input`)
    // Eval jobs: which cell of the tables.
    std::string row, domain;
    int seed = 0;
};

struct RunOptions {
    std::string out;  // DIR
    int seeds = 1;
    std::string lsf_bin;  // the `lsf` binary the commands run
    int threads = 0;      // --threads of every command (0: not passed)
};

// Folder layout (absolute or relative to the working directory like `out`).
std::string domain_root(const Plan& p, const RunOptions& o, const std::string& domain_id);
std::string run_folder(const RunOptions& o, const std::string& row, int seed, const std::string& stage);
std::string final_checkpoint(const RunOptions& o, const Row& r, int seed, const Stage& s);
std::string eval_folder(const RunOptions& o, const std::string& row, int seed, const std::string& domain_id);

// What a job's marker holds: its commands without the binary path and --resume, one per line. A job
// is done only while its marker matches (a changed --set, split or profile runs it again).
std::string job_signature(const Job& j);

// The jobs in order, their done state read from disk now (a Train job whose run folder exists but is
// not done gets --resume).
std::vector<Job> plan_jobs(const Plan& p, const RunOptions& o);

// Runs every job that is not done, in order, printing one line per job to `log`. A command that exits
// non-zero, or a job whose product is missing afterwards, throws an lsf::Error naming the command and
// its log file. Returns the number of jobs run.
int run_jobs(std::vector<Job>& jobs, const Runner& run, std::FILE* log);

// --dry-run: every command of every job not done, one per line; done jobs as "# done: TITLE".
void print_jobs(const std::vector<Job>& jobs, std::FILE* out);

}  // namespace lsf::exp
