// train_model: see train_utils.h.
#include "detectors/train_utils/train_utils.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "detectors/config/config.h"
#include "detectors/detector.h"
#include "detectors/train_utils/divergence.h"
#include "lib/io/io_util.h"
#include "nn/checkpoint.h"
#include "nn/layers.h"
#include "nn/optim/build.h"
#include "nn/param_store.h"

namespace lsf::det {
namespace fs = std::filesystem;
namespace {

int checkpoint_epoch(const fs::path& p) {  // checkpoint_epoch_N.lsf -> N, else -1
    const std::string s = p.filename().string(), pre = "checkpoint_epoch_", suf = ".lsf";
    if (s.rfind(pre, 0) != 0 || s.size() <= pre.size() + suf.size() || s.substr(s.size() - suf.size()) != suf) return -1;
    const std::string n = s.substr(pre.size(), s.size() - pre.size() - suf.size());
    return n.find_first_not_of("0123456789") == std::string::npos ? std::stoi(n) : -1;
}

// Every RNG stream of a run: the model's (ROI sampling) and each Dropout's.
std::vector<std::pair<std::string, Rng*>> run_rngs(Detector3D& det) {
    std::vector<std::pair<std::string, Rng*>> r = det.rngs();
    for (auto& [name, m] : det.module().named_modules())
        if (auto* d = dynamic_cast<nn::Dropout*>(m)) r.push_back({"dropout/" + name, &d->rng});
    return r;
}

// One checkpoint (weights, optimizer, epoch, iteration, RNG streams, config); keeps the newest keep_last.
std::string save_epoch(const std::string& dir, int epoch, int64_t it, const DetectorConfig& cfg, Detector3D& det,
                       nn::Optimizer& opt, int keep_last) {
    nn::TrainState st;
    st.epoch = epoch;
    st.it = it;
    for (auto& [name, rng] : run_rngs(det)) st.rngs.push_back({name, rng->state()});
    st.config = config_to_yaml(cfg);
    const std::string path = dir + "/checkpoint_epoch_" + std::to_string(epoch) + ".lsf";
    nn::save_checkpoint(path, det.module(), &opt, st);
    std::vector<std::pair<int, fs::path>> all;
    for (const auto& e : fs::directory_iterator(dir))
        if (checkpoint_epoch(e.path()) >= 0) all.push_back({checkpoint_epoch(e.path()), e.path()});
    std::sort(all.begin(), all.end());
    for (size_t i = 0; i + size_t(std::max(1, keep_last)) < all.size(); ++i) fs::remove(all[i].second);
    return path;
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

}  // namespace

std::string latest_checkpoint(const std::string& dir) {
    std::string best;
    int best_epoch = -1;
    if (!fs::is_directory(dir)) return best;
    for (const auto& e : fs::directory_iterator(dir)) {
        const int n = checkpoint_epoch(e.path());
        if (n > best_epoch) best_epoch = n, best = e.path().string();
    }
    return best;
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
    write_file_atomic(o.out_dir + "/" + (cfg.tag.empty() ? "config" : cfg.tag) + ".yaml", config_to_yaml(cfg));

    DetectionDataset data(cfg, o.data_root, true);
    LSF_CHECK(data.size() > 0, "training set of %s is empty", o.data_root.c_str());
    const int B = cfg.optimization.batch_size_per_gpu, E = cfg.optimization.num_epochs;
    const int64_t per_epoch = (data.size() + B - 1) / B;  // drop_last False
    Rng init(o.seed);
    std::unique_ptr<Detector3D> det = build_detector(cfg, init);
    nn::Module& model = det->module();
    nn::ParamStore store(model);
    std::unique_ptr<nn::Optimizer> opt = nn::build_optimizer(store, cfg.optimization);
    std::unique_ptr<nn::LrSchedule> sched = nn::build_scheduler(cfg.optimization, per_epoch);

    TrainResult res;
    int start_epoch = 0;
    int64_t it = 0;
    if (o.resume) {
        const std::string last = latest_checkpoint(ckpt_dir);
        if (!last.empty()) {
            const nn::TrainState st = nn::load_checkpoint(last, model, opt.get());
            start_epoch = int(st.epoch);
            it = st.it;
            for (auto& [name, rng] : run_rngs(*det)) {
                const RngState* s = st.find_rng(name);
                LSF_CHECK(s != nullptr, "%s: no RNG state '%s'", last.c_str(), name.c_str());
                rng->set_state(*s);
            }
            res.last_checkpoint = last;
        }
    }
    res.start_epoch = start_epoch;
    res.num_epochs = E;
    const std::string csv_path = o.out_dir + "/metrics.csv";
    std::ofstream csv(csv_path, it > 0 ? std::ios::app : std::ios::trunc);
    bool header = it == 0;
    DivergenceMonitor watch;  // NaN / Inf / exploding loss, NaN / Inf weights or buffers: DivergedError
    model.train();
    for (int epoch = start_epoch; epoch < E; ++epoch) {
        const std::vector<int64_t> order = Rng::from_stream(o.seed, 0x5eed0000ull + uint64_t(epoch)).permutation(data.size());
        for (int64_t k = 0; k < per_epoch; ++k) {
            if (o.max_iters >= 0 && it >= o.max_iters) return res;
            const auto t0 = std::chrono::steady_clock::now();
            Batch batch;
            for (int64_t j = k * B; j < std::min<int64_t>((k + 1) * B, data.size()); ++j)
                batch.frames.push_back(data.get_item(order[size_t(j)], o.seed, epoch));
            sched->step(it, *opt);
            opt->zero_grad();
            LossTerms l;
            try {
                l = det->training_loss(batch);
            } catch (const DivergedError& e) {
                DivergenceMonitor::rethrow_forward(e, epoch, it, res.last_checkpoint);
            }
            const double loss = l.total.item();
            watch.check_loss(loss, l.terms, epoch, it, res.last_checkpoint);
            l.total.backward();
            const double gn = nn::clip_grad_norm(store, cfg.optimization.grad_norm_clip);
            opt->step();
            watch.check_state(model, epoch, it, res.last_checkpoint);
            IterReport r{epoch, E, k, per_epoch, it, opt->lr(), gn,
                         std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), l.terms};
            write_csv_row(csv, r, header);
            header = false;
            ++it;
            res.iterations = it;
            res.last_loss = loss;
            if (on_iter) on_iter(r);
        }
        const std::string path = save_epoch(ckpt_dir, epoch + 1, it, cfg, *det, *opt, o.keep_last);
        res.last_checkpoint = path;
        res.epochs_done = epoch + 1;
        if (on_epoch) on_epoch(epoch + 1, path);
    }
    return res;
}

}  // namespace lsf::det
