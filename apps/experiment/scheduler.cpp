// Jobs of a plan and their execution (scheduler.h). Commands keep their progress bars: on a pipe
// (not a terminal) `lsf` draws one progress line every 5 s, which the runner streams and logs.
#include "apps/experiment/scheduler.h"

#include <cctype>
#include <filesystem>
#include <set>

#include "lib/core/check.h"
#include "lib/io/io_util.h"

namespace fs = std::filesystem;

namespace lsf::exp {

namespace {

const char* kMarker = "experiment_done";

bool has_any(const std::string& dir) {
    std::error_code ec;
    return fs::is_directory(dir, ec) && fs::directory_iterator(dir, ec) != fs::directory_iterator();
}

bool newer_or_same(const std::string& a, const std::string& b) {
    std::error_code ec1, ec2;
    const auto ta = fs::last_write_time(a, ec1), tb = fs::last_write_time(b, ec2);
    return !ec1 && !ec2 && ta >= tb;
}

std::vector<std::string> base_args(const RunOptions& o, const char* sub) {
    std::vector<std::string> a = {o.lsf_bin};
    std::string s = sub;
    for (size_t at = 0; at != std::string::npos;) {  // "gt-database" / "train": one word each
        const size_t sp = s.find(' ', at);
        a.push_back(s.substr(at, sp == std::string::npos ? sp : sp - at));
        at = sp == std::string::npos ? sp : sp + 1;
    }
    return a;
}

void add_threads(const RunOptions& o, std::vector<std::string>& a) {
    if (o.threads > 0) a.insert(a.end(), {"--threads", std::to_string(o.threads)});
}

// The domains the plan needs (trained on or evaluated), with the variants, in plan order.
void data_jobs(const Plan& p, const RunOptions& o, std::vector<Job>& jobs) {
    std::set<std::string> trained, evaluated;
    for (const Row& r : p.rows) {
        trained.insert(r.train_domain);
        for (const std::string& id : p.eval_domains(r))
            evaluated.insert(id);
    }
    for (const Domain& d : p.domains) {
        const bool used = trained.count(d.name) || evaluated.count(d.name);
        bool variants_used = false;
        for (const Variant& v : d.variants)
            variants_used |= evaluated.count(variant_id(d, v)) > 0;
        if (d.simulated() && (used || variants_used)) {
            Job j;
            j.kind = Job::Data;
            j.title = "simulate " + d.name;
            j.folder = domain_root(p, o, d.name);
            j.marker = j.folder + "/" + kMarker;
            j.product = j.folder + "/ImageSets/" + d.split + ".txt";
            Command sim{base_args(o, "simulate"), o.out + "/logs/data_" + d.name + ".log"};
            sim.argv.insert(sim.argv.end(),
                            {"--profile", d.profile, "--frames", std::to_string(d.frames), "--val-frames",
                             std::to_string(d.val_frames), "--seed", std::to_string(d.sim_seed), "--out", j.folder});
            add_threads(o, sim.argv);
            j.commands.push_back(sim);
            if (trained.count(d.name) && d.frames > 0) {  // the gt_sampling database of a training domain
                Command db{base_args(o, "gt-database"), sim.log};
                db.argv.push_back(j.folder);
                j.commands.push_back(db);
            }
            j.done = file_exists(j.marker) && file_exists(j.product);
            jobs.push_back(j);
        }
        for (const Variant& v : d.variants) {
            const std::string id = variant_id(d, v);
            if (!evaluated.count(id)) continue;
            Job j;
            j.kind = Job::Data;
            j.title = "downsample " + d.name + " to " + v.label;
            j.folder = domain_root(p, o, id);
            j.marker = j.folder + "/" + kMarker;
            j.product = j.folder + "/ImageSets/" + d.split + ".txt";
            Command ds{base_args(o, "downsample"), o.out + "/logs/data_" + id + ".log"};
            ds.argv.insert(ds.argv.end(),
                           {"--in", domain_root(p, o, d.name), "--out", j.folder, "--beams", std::to_string(v.beams)});
            if (v.halve) ds.argv.push_back("--halve");
            j.commands.push_back(ds);
            j.done = file_exists(j.marker) && file_exists(j.product);
            jobs.push_back(j);
        }
    }
}

Job train_job(const Plan& p, const RunOptions& o, const Row& r, int seed, const Stage& s) {
    Job j;
    j.kind = Job::Train;
    j.title = strprintf("train %s seed %d stage %s (%d epochs)", r.name.c_str(), seed, s.name.c_str(), s.epochs);
    j.folder = run_folder(o, r.name, seed, s.name);
    j.product = final_checkpoint(o, r, seed, s);
    j.marker = j.folder + "/" + kMarker;
    j.done = file_exists(j.marker) && file_exists(j.product);
    Command c{base_args(o, "train"), j.folder + "/experiment.log"};
    c.argv.insert(c.argv.end(), {"--cfg", s.cfg, "--data", domain_root(p, o, r.train_domain), "--out", j.folder,
                                 "--seed", std::to_string(p.seed_base + uint64_t(seed)), "--epochs",
                                 std::to_string(s.epochs), "--ckpt-keep", "2"});
    add_threads(o, c.argv);
    for (const auto& [ref, opt] :
         {std::make_pair(&s.pretrained, "--pretrained_model"), std::make_pair(&s.teacher, "--teacher")})
        if (!ref->empty()) {
            const Row& from = p.row(ref->row);
            for (const Stage& fs_ : from.stages)
                if (fs_.name == ref->stage) c.argv.insert(c.argv.end(), {opt, final_checkpoint(o, from, seed, fs_)});
        }
    for (const std::string& t : p.domain(r.train_domain).train_set)
        c.argv.insert(c.argv.end(), {"--set", t});
    for (const std::string& t : s.set)
        c.argv.insert(c.argv.end(), {"--set", t});
    if (!s.target_data.empty())  // self-training: the target's training frames, read as it is evaluated
        for (const std::string& t : target_data_set(p.domain(s.target_data), domain_root(p, o, s.target_data)))
            c.argv.insert(c.argv.end(), {"--set", t});
    j.commands.push_back(c);
    return j;
}

Job eval_job(const Plan& p, const RunOptions& o, const Row& r, int seed, const std::string& id) {
    const size_t at = id.find('@');
    const Domain& d = p.domain(id.substr(0, at));
    Job j;
    j.kind = Job::Eval;
    j.title = strprintf("test %s seed %d on %s", r.name.c_str(), seed, id.c_str());
    j.row = r.name, j.domain = id, j.seed = seed;
    j.folder = eval_folder(o, r.name, seed, id);
    j.product = j.folder + "/eval.json";
    j.marker = j.folder + "/" + kMarker;
    j.input = final_checkpoint(o, r, seed, r.stages.back());
    j.done = file_exists(j.marker) && file_exists(j.product) && newer_or_same(j.marker, j.input);
    Command c{base_args(o, "test"), j.folder + "/experiment.log"};
    c.argv.insert(c.argv.end(),
                  {"--ckpt", j.input, "--data", domain_root(p, o, id), "--split", d.split, "--out", j.folder});
    add_threads(o, c.argv);
    for (const std::string& t : d.eval_set)
        c.argv.insert(c.argv.end(), {"--set", t});
    j.commands.push_back(c);
    return j;
}

}  // namespace

std::string command_text(const Command& c) {
    std::string s;
    for (const std::string& a : c.argv) {
        bool plain = !a.empty();
        for (char ch : a)
            plain &=
                std::isalnum(static_cast<unsigned char>(ch)) || std::string("-_./=:,@+").find(ch) != std::string::npos;
        std::string q = a;
        if (!plain) {
            q = "'";
            for (char ch : a)
                q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
            q += "'";
        }
        s += (s.empty() ? "" : " ") + q;
    }
    return s;
}

std::string job_signature(const Job& j) {
    std::string s;
    for (const Command& c : j.commands) {
        Command rest;
        for (size_t i = 1; i < c.argv.size(); ++i)
            if (c.argv[i] != "--resume") rest.argv.push_back(c.argv[i]);
        s += command_text(rest) + "\n";
    }
    return s;
}

std::string domain_root(const Plan& p, const RunOptions& o, const std::string& id) {
    const size_t at = id.find('@');
    if (at != std::string::npos) return o.out + "/data/" + id;  // a variant: always made by the runner
    const Domain& d = p.domain(id);
    return d.simulated() ? o.out + "/data/" + d.name : d.root;
}

std::string run_folder(const RunOptions& o, const std::string& row, int seed, const std::string& stage) {
    return o.out + "/runs/" + row + "/seed" + std::to_string(seed) + "/" + stage;
}

std::string final_checkpoint(const RunOptions& o, const Row& r, int seed, const Stage& s) {
    return run_folder(o, r.name, seed, s.name) + "/ckpt/checkpoint_epoch_" + std::to_string(s.epochs) + ".lsf";
}

std::string eval_folder(const RunOptions& o, const std::string& row, int seed, const std::string& id) {
    return o.out + "/eval/" + row + "/seed" + std::to_string(seed) + "/" + id;
}

std::vector<Job> plan_jobs(const Plan& p, const RunOptions& o) {
    LSF_CHECK(o.seeds >= 1, "experiment: seeds must be >= 1");
    std::vector<Job> jobs;
    data_jobs(p, o, jobs);
    for (int seed = 0; seed < o.seeds; ++seed)
        for (const Row& r : p.rows)  // plan order puts referenced rows first
            for (const Stage& s : r.stages)
                jobs.push_back(train_job(p, o, r, seed, s));
    for (int seed = 0; seed < o.seeds; ++seed)
        for (const Row& r : p.rows)
            for (const std::string& id : p.eval_domains(r))
                jobs.push_back(eval_job(p, o, r, seed, id));
    // A job whose commands changed since it finished (another --set, split, profile) runs again.
    for (Job& j : jobs)
        if (j.done && read_file_text(j.marker) != job_signature(j)) j.done = false;
    // A job is stale when one it depends on will run again (a retrained checkpoint is re-evaluated).
    std::set<std::string> rerun;
    for (Job& j : jobs) {
        for (const Command& c : j.commands)
            for (const std::string& a : c.argv)
                if (rerun.count(a)) j.done = false;
        if (!j.done) rerun.insert(j.kind == Job::Data ? j.folder : j.product);
        // An interrupted run (its folder holds checkpoints or metrics): continue it.
        if (!j.done && j.kind == Job::Train && (has_any(j.folder + "/ckpt") || file_exists(j.folder + "/metrics.csv")))
            j.commands.back().argv.push_back("--resume");
    }
    return jobs;
}

int run_jobs(std::vector<Job>& jobs, const Runner& run, std::FILE* log) {
    int todo = 0, ran = 0;
    for (const Job& j : jobs)
        todo += !j.done;
    for (Job& j : jobs) {
        if (j.done) {
            std::fprintf(log, "experiment: done already: %s\n", j.title.c_str());
            continue;
        }
        std::fprintf(log, "experiment: [%d/%d] %s\n", ran + 1, todo, j.title.c_str());
        std::fflush(log);
        fs::create_directories(j.folder);
        for (const Command& c : j.commands) {
            fs::create_directories(fs::path(c.log).parent_path());
            const int code = run(c);
            LSF_CHECK(code == 0, "experiment: %s failed (exit code %d): %s\n  log: %s", j.title.c_str(), code,
                      command_text(c).c_str(), c.log.c_str());
        }
        LSF_CHECK(file_exists(j.product), "experiment: %s finished but %s is missing: %s\n  log: %s", j.title.c_str(),
                  j.product.c_str(), command_text(j.commands.back()).c_str(), j.commands.back().log.c_str());
        write_file_atomic(j.marker, job_signature(j));
        j.done = true;
        ++ran;
    }
    return ran;
}

void print_jobs(const std::vector<Job>& jobs, std::FILE* out) {
    for (const Job& j : jobs) {
        if (j.done) {
            std::fprintf(out, "# done: %s\n", j.title.c_str());
            continue;
        }
        std::fprintf(out, "# %s\n", j.title.c_str());
        for (const Command& c : j.commands)
            std::fprintf(out, "%s\n", command_text(c).c_str());
    }
}

}  // namespace lsf::exp
