// St3dStep: see st3d_trainer.h.
#include "detectors/self_training/st3d_trainer.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "detectors/train_utils/train_utils.h"
#include "lib/augment/aug_frame.h"
#include "lib/autograd/autograd.h"
#include "lib/core/check.h"
#include "lib/io/io_util.h"
#include "lib/io/run_folder.h"
#include "lib/ops/ops.h"

namespace lsf::det {
namespace fs = std::filesystem;
namespace {

constexpr const char* kStateName = "st3d/ps_label";  // i64 (2): the round's epoch, its file fingerprint
constexpr uint64_t kSourceSeed = 0x5352435f53543344ull;  // source batches: a stream apart from the target's

int64_t as_i64(uint64_t v) {
    int64_t r;
    static_assert(sizeof r == sizeof v, "");
    std::memcpy(&r, &v, sizeof r);
    return r;
}

}  // namespace

std::string St3dStep::label_path(const std::string& out_dir, int epoch) {
    return out_dir + "/ps_label/ps_label_e" + std::to_string(epoch) + ".txt";
}

DetectorConfig St3dStep::target_config(const DetectorConfig& cfg, int level) {
    LSF_CHECK(cfg.data_config_tar && cfg.self_train, "config %s: ST3D needs DATA_CONFIG_TAR and SELF_TRAIN",
              cfg.source_file.c_str());
    DetectorConfig t = cfg;
    t.data_config = cfg.data_config_tar->data;
    t.data_config.data_augmentor =
        prog_aug_config(t.data_config.data_augmentor, cfg.self_train->prog_aug.scale, level);
    return t;
}

St3dStep::St3dStep(const StepContext& ctx, const St3dTrainOptions& o)
    : cfg_(ctx.cfg), st_(*ctx.cfg.self_train), opts_(ctx.opts), src_(ctx.data), model_(ctx.model), o_(o) {
    const DetectorConfig t = target_config(cfg_, 0);
    tar_root_ = t.data_config.data_path;
    // Pseudo-labels are made in test mode (no augmentation), on the target's training split.
    tar_eval_ = std::make_unique<DetectionDataset>(t, tar_root_, false, t.data_config.data_split.train, false);
    set_aug_level(0);
    LSF_CHECK(tar_eval_->size() == tar_train_->size(), "ST3D target %s: %lld frames in test mode, %lld in training",
              tar_root_.c_str(), (long long)tar_eval_->size(), (long long)tar_train_->size());
    if (!opts_.resume) {  // a fresh run: an earlier run's rounds are not this run's
        std::error_code ec;
        fs::remove_all(opts_.out_dir + "/ps_label", ec);
    }
    fs::create_directories(opts_.out_dir + "/ps_label");
    for (const std::string& f : remove_stale_temp_files(opts_.out_dir + "/ps_label"))
        log("removed a stale temporary file " + f);
    log(strprintf("ST3D self-training: target %s (%lld frames, labels not read), SCORE_THRESH %g, NEG_THRESH %g, "
                  "memory ensemble %s, source data %s", tar_root_.c_str(), (long long)tar_train_->size(),
                  st_.score_thresh[0], st_.neg_thresh.empty() ? 0.0 : st_.neg_thresh[0],
                  st_.memory_ensemble.enabled ? "on" : "off", st_.src.use_data ? "used" : "unused"));
}

int64_t St3dStep::epoch_frames() const { return tar_train_->size(); }

void St3dStep::log(const std::string& s) const {
    if (o_.log) o_.log(s);
    else std::fprintf(stderr, "%s\n", s.c_str());
}

void St3dStep::set_aug_level(int level) {
    if (level == aug_level_) return;
    const DetectorConfig t = target_config(cfg_, level);
    tar_train_ = std::make_unique<DetectionDataset>(t, tar_root_, true, t.data_config.data_split.train, false);
    if (aug_level_ >= 0)
        log(strprintf("ST3D PROG_AUG: target augmentation ranges widened x%g (%d updates)",
                      std::pow(st_.prog_aug.scale, level), level));
    aug_level_ = level;
}

PseudoLabelSet St3dStep::generate(int epoch, const PseudoLabelSet* previous) {
    const bool ensemble = st_.memory_ensemble.enabled && epoch > 0;
    LSF_CHECK(!ensemble || previous, "ST3D: the memory ensemble of epoch %d has no previous round", epoch);
    PseudoLabelSet s;
    s.epoch = epoch;
    const int64_t N = tar_eval_->size(), B = cfg_.optimization.batch_size_per_gpu;
    model_.module().eval();
    for (int64_t b0 = 0; b0 < N; b0 += B) {
        Batch batch;
        for (int64_t i = b0; i < std::min(N, b0 + B); ++i) {
            Rng unused = DetectionDataset::item_rng(i, opts_.seed, epoch);  // test mode draws nothing
            batch.frames.push_back(tar_eval_->get_item(i, unused));
        }
        const std::vector<Detections> dets = model_.predict(batch);
        for (int64_t i = b0; i < std::min(N, b0 + B); ++i) {
            const std::string& id = tar_eval_->frame_id(i);
            FramePseudoLabels f = pseudo_labels_from_detections(dets[size_t(i - b0)], st_.score_thresh, st_.neg_thresh);
            if (ensemble) {
                const auto old = previous->frames.find(id);
                LSF_CHECK(old != previous->frames.end(), "ST3D: frame %s has no pseudo-labels of epoch %d", id.c_str(),
                          previous->epoch);
                f = memory_ensemble(old->second, f, st_.memory_ensemble);
            }
            s.frames[id] = std::move(f);
        }
    }
    model_.module().train();
    return s;
}

void St3dStep::adopt(PseudoLabelSet s, const std::string& path, const char* how) {
    LSF_CHECK(int64_t(s.frames.size()) == tar_train_->size(), "%s: pseudo-labels of %zu frames, the target %s has %lld",
              path.c_str(), s.frames.size(), tar_root_.c_str(), (long long)tar_train_->size());
    for (int64_t i = 0; i < tar_train_->size(); ++i)
        LSF_CHECK(s.frames.count(tar_train_->frame_id(i)), "%s: no pseudo-labels for target frame %s", path.c_str(),
                  tar_train_->frame_id(i).c_str());
    for (const auto& [id, boxes] : s.frames)
        for (const PseudoBox& p : boxes)
            LSF_CHECK(p.label != 0 && size_t(std::abs(p.label)) <= cfg_.class_names.size(),
                      "%s: frame %s: label %d outside +-1..%zu (CLASS_NAMES)", path.c_str(), id.c_str(), p.label,
                      cfg_.class_names.size());
    labels_ = std::move(s);
    labels_hash_ = file_fingerprint(path);
    const PseudoLabelCounts c = count_pseudo_labels(labels_);
    log(strprintf("ST3D pseudo-labels of epoch %d %s %s: %lld positive, %lld ignored boxes on %lld frames (%.2f / %.2f "
                  "per frame)", labels_.epoch, how, path.c_str(), (long long)c.positive, (long long)c.ignored,
                  (long long)c.frames, double(c.positive) / double(std::max<int64_t>(c.frames, 1)),
                  double(c.ignored) / double(std::max<int64_t>(c.frames, 1))));
}

// The round a resumed checkpoint trained with, checked against its fingerprint.
void St3dStep::load_recorded(int before_epoch) {
    LSF_CHECK(recorded_epoch_ >= 0, "ST3D --resume: the checkpoint holds no pseudo-label record ('%s'); delete the "
              "run folder to start over", kStateName);
    LSF_CHECK(recorded_epoch_ <= before_epoch, "ST3D --resume: %s trained with pseudo-labels of epoch %d, after epoch %d",
              recorded_ckpt_.c_str(), recorded_epoch_, before_epoch);
    const std::string path = label_path(opts_.out_dir, recorded_epoch_);
    LSF_CHECK(file_exists(path), "ST3D --resume: %s trained with %s, which is missing", recorded_ckpt_.c_str(),
              path.c_str());
    LSF_CHECK(file_fingerprint(path) == recorded_hash_, "ST3D --resume: %s differs from the pseudo-labels %s trained "
              "with (fingerprint); delete the run folder to start over", path.c_str(), recorded_ckpt_.c_str());
    adopt(read_pseudo_labels(path), path, "reloaded from");
}

void St3dStep::ensure_pseudo_labels(int epoch) {
    if (is_pseudo_label_epoch(st_, epoch)) {
        if (labels_.epoch == epoch) return;
        const std::string path = label_path(opts_.out_dir, epoch);
        if (file_exists(path)) {  // made by this run before it was interrupted: the same weights made it
            if (recorded_epoch_ == epoch)
                LSF_CHECK(file_fingerprint(path) == recorded_hash_, "ST3D --resume: %s differs from the pseudo-labels "
                          "%s trained with (fingerprint)", path.c_str(), recorded_ckpt_.c_str());
            adopt(read_pseudo_labels(path), path, "reloaded from");
            return;
        }
        if (labels_.epoch < 0 && epoch > 0) load_recorded(epoch - 1);  // the previous round, for the ensemble
        log(strprintf("ST3D: predicting the %lld target training frames for the pseudo-labels of epoch %d",
                      (long long)tar_eval_->size(), epoch));
        const auto t0 = std::chrono::steady_clock::now();
        PseudoLabelSet s = generate(epoch, labels_.epoch >= 0 ? &labels_ : nullptr);
        write_pseudo_labels(path, s);
        const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        adopt(std::move(s), path, strprintf("(%.1f s) written to", sec).c_str());
        return;
    }
    if (labels_.epoch >= 0) return;
    if (epoch == 0) {  // INIT_PS (validate_self_train_config: the first epoch has pseudo-labels)
        PseudoLabelSet s = read_pseudo_labels(st_.init_ps);
        s.epoch = 0;
        const std::string path = label_path(opts_.out_dir, 0);
        write_pseudo_labels(path, s);
        adopt(std::move(s), path, ("from INIT_PS " + st_.init_ps + ", written to").c_str());
        return;
    }
    load_recorded(epoch);
}

FrameData St3dStep::target_item(int64_t i, int epoch) const {
    const DetectionDataset& d = *tar_train_;
    Rng rng = DetectionDataset::item_rng(i, opts_.seed, epoch);
    auto make = [&](int64_t j, Rng& r) {
        augment::AugFrame a = d.load_frame(j);
        LSF_CHECK(a.boxes.empty(), "ST3D: target frame %s came with label boxes", d.frame_id(j).c_str());
        const FramePseudoLabels& pl = labels_.frames.at(d.frame_id(j));
        for (const PseudoBox& p : pl) {
            a.boxes.push_back(p.box);
            a.names.push_back(cfg_.class_names[size_t(std::abs(p.label) - 1)]);
        }
        d.augmentor()->forward(&a, r);
        LSF_CHECK(a.boxes.size() == pl.size(), "ST3D: the target augmentation changed frame %s's %zu boxes to %zu",
                  d.frame_id(j).c_str(), pl.size(), a.boxes.size());
        for (size_t b = 0; b < pl.size(); ++b)
            if (pl[b].label < 0) a.names[b] = kIgnoredNamePrefix + a.names[b];
        return d.finish_frame(std::move(a), r, "target frame " + d.frame_id(j));
    };
    return d.replace_empty(i, rng, make, [](const FrameData& f) { return f.voxels.num_voxels == 0; });
}

FrameData St3dStep::source_item(int64_t q) const {  // ST3D's DataReader: the source cycled in shuffled passes
    const int64_t n = src_.size(), pass = q / n;
    const std::vector<int64_t> order = Rng::from_stream(opts_.seed ^ kSourceSeed, uint64_t(pass)).permutation(n);
    return src_.get_item(order[size_t(q % n)], opts_.seed ^ kSourceSeed, pass);
}

StepOutput St3dStep::loss(const std::vector<int64_t>& indices, int epoch, int64_t it) {
    ensure_pseudo_labels(epoch);
    set_aug_level(prog_aug_level(st_, epoch));
    StepOutput out;
    Batch tb;
    double pos = 0, ign = 0;
    for (int64_t i : indices) {
        for (const PseudoBox& p : labels_.frames.at(tar_train_->frame_id(i))) (p.label > 0 ? pos : ign) += 1;
        tb.frames.push_back(target_item(i, epoch));
    }
    LossTerms lt = model_.training_loss(tb);
    out.loss.total = st_.tar.loss_weight == 1.0 ? lt.total : mul_scalar(lt.total, st_.tar.loss_weight);
    for (const auto& [name, v] : lt.terms) out.loss.terms.push_back({"st_" + name, v});
    if (st_.src.use_data) {
        Batch sb;
        const int64_t B = cfg_.optimization.batch_size_per_gpu;
        for (size_t b = 0; b < indices.size(); ++b) sb.frames.push_back(source_item(it * B + int64_t(b)));
        if (st_.src.use_grad) {
            LossTerms ls = model_.training_loss(sb);
            out.loss.total = add(out.loss.total, mul_scalar(ls.total, st_.src.loss_weight));
            out.loss.terms.insert(out.loss.terms.end(), ls.terms.begin(), ls.terms.end());
        } else {  // ST3D's SRC.USE_GRAD False: forwarded (BatchNorm statistics), gradient dropped
            NoGradGuard no_grad;
            const LossTerms ls = model_.training_loss(sb);
            out.loss.terms.insert(out.loss.terms.end(), ls.terms.begin(), ls.terms.end());
        }
    }
    out.metrics = {{"pos_ps_box", pos / double(indices.size())}, {"ign_ps_box", ign / double(indices.size())}};
    return out;
}

std::vector<nn::NamedTensor> St3dStep::state() const {
    return {{kStateName, Tensor::from_vector<int64_t>({labels_.epoch, as_i64(labels_hash_)}, {2})}};
}

void St3dStep::load_state(const std::vector<nn::NamedTensor>& extra, const std::string& path) {
    for (const nn::NamedTensor& t : extra) {
        if (t.name != kStateName) continue;
        LSF_CHECK(t.tensor.dtype() == DType::i64 && t.tensor.numel() == 2, "%s: '%s' is %s, expected i64 (2)",
                  path.c_str(), kStateName, t.tensor.str().c_str());
        const std::vector<int64_t> v = t.tensor.to_vector<int64_t>();
        recorded_epoch_ = int(v[0]);
        std::memcpy(&recorded_hash_, &v[1], sizeof recorded_hash_);
        recorded_ckpt_ = path;
    }
}

StepFactory st3d_step_factory(const St3dTrainOptions& opts) {
    return [opts](const StepContext& ctx) -> std::unique_ptr<TrainStep> { return std::make_unique<St3dStep>(ctx, opts); };
}

}  // namespace lsf::det
