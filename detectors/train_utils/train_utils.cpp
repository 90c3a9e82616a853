// train_model: see train_utils.h.
#include "detectors/train_utils/train_utils.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "detectors/config/config.h"
#include "detectors/detector.h"
#include "detectors/train_utils/divergence.h"
#include "lib/autograd/autograd.h"
#include "lib/io/io_util.h"
#include "lib/io/run_folder.h"
#include "nn/checkpoint.h"
#include "nn/layers.h"
#include "nn/optim/build.h"
#include "nn/param_store.h"

namespace lsf::det {
namespace fs = std::filesystem;
namespace {

// checkpoint_epoch_N.lsf -> (N, max), checkpoint_epoch_N_iter_I.lsf -> (N, I): sorts by age.
// {-1, -1} for other names.
std::pair<int64_t, int64_t> checkpoint_key(const fs::path& p) {
    const std::string s = p.filename().string(), pre = "checkpoint_epoch_", suf = ".lsf";
    const std::pair<int64_t, int64_t> none{-1, -1};
    if (s.rfind(pre, 0) != 0 || s.size() <= pre.size() + suf.size() || s.substr(s.size() - suf.size()) != suf) return none;
    std::string n = s.substr(pre.size(), s.size() - pre.size() - suf.size()), i;
    const size_t u = n.find("_iter_");
    if (u != std::string::npos) i = n.substr(u + 6), n = n.substr(0, u);
    auto number = [](const std::string& t, int64_t* v) {
        long long x = 0;
        const bool ok = !t.empty() && t.find_first_not_of("0123456789") == std::string::npos && parse_int(t, &x);
        *v = x;
        return ok;
    };
    int64_t e = 0, it = INT64_MAX;
    if (!number(n, &e) || (u != std::string::npos && !number(i, &it))) return none;
    return {e, it};
}
bool is_partial(const fs::path& p) { return checkpoint_key(p).second != INT64_MAX; }

// Every RNG stream of a run: the model's (ROI sampling), each Dropout's and the step's.
std::vector<std::pair<std::string, Rng*>> run_rngs(Detector3D& det, TrainStep& step) {
    std::vector<std::pair<std::string, Rng*>> r = det.rngs();
    for (auto& [name, m] : det.module().named_modules())
        if (auto* d = dynamic_cast<nn::Dropout*>(m)) r.push_back({"dropout/" + name, &d->rng});
    for (auto& s : step.rngs()) r.push_back(s);
    return r;
}

// One checkpoint (weights, optimizer, epoch, iteration, RNG streams, the step's state, config) at
// `path`; then the partial checkpoints it supersedes go, and the newest keep_last are kept.
std::string save_checkpoint_at(const std::string& dir, const std::string& name, int epoch, int64_t it,
                               const DetectorConfig& cfg, Detector3D& det, nn::Optimizer& opt, int keep_last,
                               TrainStep& step) {
    nn::TrainState st;
    st.epoch = epoch;
    st.it = it;
    for (auto& [rname, rng] : run_rngs(det, step)) st.rngs.push_back({rname, rng->state()});
    st.extra = step.state();
    st.config = config_to_yaml(cfg);
    const std::string path = dir + "/" + name;
    nn::save_checkpoint(path, det.module(), &opt, st);
    const auto key = checkpoint_key(path);
    std::vector<std::pair<std::pair<int64_t, int64_t>, fs::path>> all;
    for (const auto& e : fs::directory_iterator(dir)) {
        const auto k = checkpoint_key(e.path());
        if (k.first < 0) continue;
        if (k < key && is_partial(e.path())) fs::remove(e.path());
        else all.push_back({k, e.path()});
    }
    std::sort(all.begin(), all.end());
    for (size_t i = 0; i + size_t(std::max(1, keep_last)) < all.size(); ++i) fs::remove(all[i].second);
    return path;
}
std::string save_epoch(const std::string& dir, int epoch, int64_t it, const DetectorConfig& cfg, Detector3D& det,
                       nn::Optimizer& opt, int keep_last, TrainStep& step) {
    return save_checkpoint_at(dir, "checkpoint_epoch_" + std::to_string(epoch) + ".lsf", epoch, it, cfg, det, opt,
                              keep_last, step);
}

void note(const TrainOptions& o, const std::string& s) {
    if (o.on_note) o.on_note(s);
    else std::fprintf(stderr, "%s\n", s.c_str());
}

// Before a run (the caller holds the folder's lock): stale temporary files go; a fresh run refuses
// an earlier run's checkpoints and metrics unless o.overwrite (then they go).
void prepare_run_folder(const TrainOptions& o, const std::string& ckpt_dir) {
    for (const std::string& d : {o.out_dir, ckpt_dir})
        for (const std::string& f : remove_stale_temp_files(d)) note(o, "removed a stale temporary file " + f);
    if (o.resume) return;
    std::vector<std::string> old = list_checkpoints(ckpt_dir);
    for (const char* f : {"metrics.csv", "eval_metrics.csv"})
        if (file_size(o.out_dir + "/" + f) > 0) old.push_back(o.out_dir + "/" + f);
    if (old.empty()) return;
    LSF_CHECK(o.overwrite, "%s holds an earlier run (%s%s); pass --resume to continue it or --overwrite to delete "
              "its checkpoints and metrics and start over", o.out_dir.c_str(), old[0].c_str(),
              old.size() > 1 ? strprintf(" and %zu more", old.size() - 1).c_str() : "");
    for (const std::string& f : old) fs::remove(f);
    fs::remove_all(o.out_dir + "/eval");
    note(o, strprintf("--overwrite: deleted %zu files of the earlier run in %s", old.size(), o.out_dir.c_str()));
}

std::vector<std::string> split_csv_head(const std::string& line) {  // the first two cells
    std::vector<std::string> cells;
    size_t b = 0;
    for (int k = 0; k < 2 && b <= line.size(); ++k) {
        const size_t e = std::min(line.find(',', b), line.size());
        cells.push_back(line.substr(b, e - b));
        b = e + 1;
    }
    return cells;
}

// metrics.csv on resume: the header and the rows of iterations before `it` (a run killed after its
// last checkpoint logged rows that are trained again), rewritten atomically. Returns whether the
// kept file is empty (a header is due).
bool trim_metrics(const std::string& path, int64_t it) {
    if (!file_exists(path)) return true;
    const std::vector<std::string> lines = split_lines(read_file_text(path));
    std::string kept;
    for (size_t i = 0; i < lines.size(); ++i) {
        const std::vector<std::string> cells = split_csv_head(lines[i]);
        long long row_it = -1;
        if (i == 0 && !cells.empty() && cells[0] == "epoch") kept += lines[i] + "\n";
        else if (cells.size() >= 2 && parse_int(cells[1], &row_it) && row_it < it) kept += lines[i] + "\n";
    }
    write_file_atomic(path, kept);
    return kept.empty();
}

void write_csv_row(std::ostream& csv, const IterReport& r, bool header) {
    if (header) {
        csv << "epoch,iter,lr,grad_norm,seconds";
        for (const auto& t : r.terms) csv << "," << t.first;
        csv << "\n";
    }
    csv << r.epoch + 1 << "," << r.total_iter << "," << r.lr << "," << r.grad_norm << "," << r.seconds;
    for (const auto& t : r.terms) csv << "," << t.second;
    csv << "\n" << std::flush;
}

// --resume: loads the checkpoint to continue (o.resume_from, else the newest valid one, warning
// about damaged newer ones) into det and opt; sets the epochs done, the iteration and, for a
// partial checkpoint, the step inside the epoch. Returns its path ("" = none: from scratch).
std::string resume_into(const TrainOptions& o, const std::string& ckpt_dir, int64_t per_epoch, Detector3D& det,
                        nn::Optimizer& opt, TrainStep& step, int* start_epoch, int64_t* it, int64_t* first_k) {
    std::vector<std::string> damaged;
    const std::string last = !o.resume_from.empty() ? o.resume_from : resume_checkpoint(ckpt_dir, &damaged);
    for (const std::string& d : damaged) note(o, "warning: --resume skips the damaged checkpoint " + d);
    if (last.empty()) return last;
    const nn::TrainState st = nn::load_checkpoint(last, det.module(), &opt);
    *start_epoch = int(st.epoch);
    *it = st.it;
    for (auto& [name, rng] : run_rngs(det, step)) {
        const RngState* s = st.find_rng(name);
        LSF_CHECK(s != nullptr, "%s: no RNG state '%s'", last.c_str(), name.c_str());
        rng->set_state(*s);
    }
    step.load_state(st.extra, last);
    if (is_partial(last)) {
        *first_k = *it - int64_t(*start_epoch) * per_epoch;
        LSF_CHECK(*first_k > 0 && *first_k < per_epoch,
                  "%s: iteration %lld is not inside epoch %d of %lld iterations (the training set or the batch "
                  "size changed since)", last.c_str(), (long long)*it, *start_epoch + 1, (long long)per_epoch);
    }
    return last;
}

}  // namespace

StepOutput PlainStep::loss(const std::vector<int64_t>& indices, int epoch, int64_t) {
    Batch batch;
    for (int64_t i : indices) batch.frames.push_back(data_.get_item(i, seed_, epoch));
    return {model_.training_loss(batch), {}};
}

std::vector<std::string> list_checkpoints(const std::string& dir) {
    std::vector<std::pair<std::pair<int64_t, int64_t>, std::string>> all;
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return {};
    for (const auto& e : fs::directory_iterator(dir))
        if (checkpoint_key(e.path()).first >= 0) all.push_back({checkpoint_key(e.path()), e.path().string()});
    std::sort(all.rbegin(), all.rend());
    std::vector<std::string> out;
    for (auto& [k, p] : all) out.push_back(p);
    return out;
}

std::string latest_checkpoint(const std::string& dir) {
    const std::vector<std::string> all = list_checkpoints(dir);
    return all.empty() ? "" : all[0];
}

std::string resume_checkpoint(const std::string& dir, std::vector<std::string>* damaged) {
    for (const std::string& p : list_checkpoints(dir)) {
        try {
            nn::checkpoint_read(p);
            return p;
        } catch (const Error& e) {
            if (damaged) damaged->push_back(p + ": " + e.what());
        }
    }
    return "";
}

TrainResult train_model(const DetectorConfig& cfg_in, const TrainOptions& o,
                        const std::function<void(const IterReport&)>& on_iter,
                        const std::function<void(int, const std::string&)>& on_epoch) {
    DetectorConfig cfg = cfg_in;
    if (o.epochs > 0) cfg.optimization.num_epochs = o.epochs;
    if (o.batch_size > 0) cfg.optimization.batch_size_per_gpu = o.batch_size;
    validate_config(cfg);
    const std::string ckpt_dir = o.out_dir + "/ckpt";
    fs::create_directories(ckpt_dir);
    prepare_run_folder(o, ckpt_dir);
    write_file_atomic(o.out_dir + "/" + (cfg.tag.empty() ? "config" : cfg.tag) + ".yaml", config_to_yaml(cfg));

    DetectionDataset data(cfg, o.data_root, true);
    LSF_CHECK(data.size() > 0, "training set of %s is empty", o.data_root.c_str());
    const int B = cfg.optimization.batch_size_per_gpu, E = cfg.optimization.num_epochs;
    Rng init(o.seed);
    std::unique_ptr<Detector3D> det = build_detector(cfg, init);
    det->set_train_precision(nn::parse_precision(cfg.optimization.precision));
    nn::Module& model = det->module();
    nn::ParamStore store(model);
    std::unique_ptr<nn::Optimizer> opt = nn::build_optimizer(store, cfg.optimization);
    if (!o.pretrained_model.empty()) {
        const std::vector<std::string> skipped = nn::load_model_state(o.pretrained_model, model, false);
        if (o.on_pretrained) o.on_pretrained(skipped);
    }
    const StepContext ctx{cfg, o, data, *det};
    std::unique_ptr<TrainStep> step = o.step ? o.step(ctx) : std::make_unique<PlainStep>(ctx, o.seed);
    const int64_t frames_per_epoch = step->epoch_frames() >= 0 ? step->epoch_frames() : data.size();  // ST3D: target
    LSF_CHECK(frames_per_epoch > 0, "the training step has no frames to iterate over");
    const int64_t per_epoch = (frames_per_epoch + B - 1) / B;  // drop_last False
    std::unique_ptr<nn::LrSchedule> sched = nn::build_scheduler(cfg.optimization, per_epoch);

    TrainResult res;
    int start_epoch = 0;
    int64_t it = 0, first_k = 0;  // first_k: where a partial checkpoint's epoch continues
    if (o.resume)
        res.last_checkpoint = resume_into(o, ckpt_dir, per_epoch, *det, *opt, *step, &start_epoch, &it, &first_k);
    res.start_epoch = start_epoch;
    res.num_epochs = E;
    const std::string csv_path = o.out_dir + "/metrics.csv";
    bool header = it == 0 || trim_metrics(csv_path, it);
    std::ofstream csv(csv_path, it > 0 ? std::ios::app : std::ios::trunc);
    int64_t trained = 0;  // steps of this run
    DivergenceMonitor watch;  // NaN / Inf / exploding loss, NaN / Inf weights or buffers: DivergedError
    model.train();
    for (int epoch = start_epoch; epoch < E; ++epoch) {
        const std::vector<int64_t> order = Rng::from_stream(o.seed, 0x5eed0000ull + uint64_t(epoch)).permutation(frames_per_epoch);
        for (int64_t k = epoch == start_epoch ? first_k : 0; k < per_epoch; ++k) {
            if (o.max_iters >= 0 && it >= o.max_iters) {
                if (trained > 0 && k > 0)  // stopped inside an epoch: keep what was trained
                    res.last_checkpoint = save_checkpoint_at(
                        ckpt_dir, strprintf("checkpoint_epoch_%d_iter_%lld.lsf", epoch + 1, (long long)it), epoch, it,
                        cfg, *det, *opt, o.keep_last, *step);
                return res;
            }
            const auto t0 = std::chrono::steady_clock::now();
            std::vector<int64_t> frames;
            for (int64_t j = k * B; j < std::min<int64_t>((k + 1) * B, frames_per_epoch); ++j)
                frames.push_back(order[size_t(j)]);
            sched->step(it, *opt);
            opt->zero_grad();
            StepOutput so;
            try {
                so = step->loss(frames, epoch, it);
            } catch (const DivergedError& e) {
                DivergenceMonitor::rethrow_forward(e, epoch, it, res.last_checkpoint);
            }
            LossTerms& l = so.loss;
            const double loss = l.total.item();
            watch.check_loss(loss, l.terms, epoch, it, res.last_checkpoint);
            backward(l.total);
            const double gn = nn::clip_grad_norm(store, cfg.optimization.grad_norm_clip);
            step->before_update();
            opt->step();
            step->after_update();
            watch.check_state(model, epoch, it, res.last_checkpoint);
            IterReport r{epoch, E, k, per_epoch, it, opt->lr(), gn,
                         std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), l.terms};
            r.terms.insert(r.terms.end(), so.metrics.begin(), so.metrics.end());
            write_csv_row(csv, r, header);
            header = false;
            ++it;
            ++trained;
            res.iterations = it;
            res.last_loss = loss;
            if (on_iter) on_iter(r);
        }
        step->end_epoch(epoch);
        const std::string path = save_epoch(ckpt_dir, epoch + 1, it, cfg, *det, *opt, o.keep_last, *step);
        res.last_checkpoint = path;
        res.epochs_done = epoch + 1;
        if (on_epoch) on_epoch(epoch + 1, path);
    }
    return res;
}

}  // namespace lsf::det
