// LsfStep: see lsf_trainer.h. One iteration follows docs/method.md ("One S2 iteration"): data,
// selection, teacher (no gradient), student (own training path; FCA / GERA on the shared ROIs from
// inside its forward, right after its BEV map, so its shared_fc_layer sees the shared ROIs first
// and then its own, as in 3DOD-LSF), total loss. The EMA update runs in before/after_update.
#include "detectors/lsf/lsf_trainer.h"

#include <chrono>

#include "detectors/config/config.h"
#include "detectors/config/grid_info.h"
#include "detectors/lsf/fca.h"
#include "detectors/lsf/gera.h"
#include "detectors/lsf/lsf_data.h"
#include "detectors/lsf/selection.h"
#include "detectors/lsf/teacher.h"
#include "detectors/train_utils/train_utils.h"
#include "detectors/two_stage.h"
#include "lib/autograd/autograd.h"
#include "lib/core/check.h"
#include "lib/ops/ops.h"
#include "nn/checkpoint.h"

namespace lsf::det {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

const char* kCounts = "lsf/selection_counts";
const char* kTeacher = "lsf/teacher/";

// Computes FCA (and GERA for SECOND-IoU) on the shared ROIs when the student's backbone_2d has
// produced its map; for PV-RCNN, GERA when its point_head has scored the keypoints (PVRCNNHead's
// RoI-grid input: pfe's point_coords and point_head's point_features_scored).
class SharedRoiHook : public StageObserver {
public:
    std::function<void(const Tensor& bev)> on_bev;
    std::function<void(const Tensor& point_coords, const Tensor& point_features)> on_keypoints;
    bool fired = false, fired_keypoints = false;
    void on_stage_end(const char* stage, const StageTap& tap) override {
        const std::string s(stage);
        if (s == "pfe" && on_keypoints) {
            const Tensor* c = tap.find("point_coords");
            LSF_CHECK(c != nullptr && c->defined(), "LSF: the student's pfe gave no point_coords");
            point_coords_ = *c;
        }
        if (s == "point_head" && on_keypoints) {
            const Tensor* f = tap.find("point_features_scored");
            LSF_CHECK(f != nullptr && f->defined() && point_coords_.defined(),
                      "LSF: the student's point_head gave no point_features_scored (or pfe no point_coords)");
            on_keypoints(point_coords_, *f);
            fired_keypoints = true;
        }
        if (s != "backbone_2d") return;
        const Tensor* bev = tap.find("spatial_features_2d");
        LSF_CHECK(bev != nullptr && bev->defined(), "LSF: the student's backbone_2d gave no spatial_features_2d");
        on_bev(*bev);
        fired = true;
    }

private:
    Tensor point_coords_;
};

}  // namespace

LsfStep::LsfStep(const StepContext& ctx, const LsfTrainOptions& opts)
    : cfg_(ctx.cfg), data_(ctx.data), student_(ctx.model), seed_(ctx.opts.seed), opts_(opts),
      selection_rng_(Rng::from_stream(ctx.opts.seed, 0x15f5e1ec7ull)),
      teacher_rng_(Rng::from_stream(ctx.opts.seed, 0x15f7eac4e5ull)) {
    LSF_CHECK(cfg_.lsf.has_value(), "LSF training: config %s has no LSF section", cfg_.source_file.c_str());
    lsf_ = *cfg_.lsf;
    cands_ = parse_candidates(lsf_.candidates);
    selection_ = selection_mode(lsf_);
    fca_mode_ = fca_mode(lsf_);
    teacher_mode_ = teacher_mode(lsf_);
    gera_ = gera_options(lsf_);
    counts_.assign(cands_.size(), 0);
    epoch_counts_.assign(cands_.size(), 0);
    grid_ = grid_info(cfg_);
    if (lsf_.fca.weight == 0 && lsf_.gera.weight == 0) return;  // stage 1: no teacher
    LSF_CHECK(student_.two_stage() != nullptr, "LSF alignment (LSF.FCA.WEIGHT / LSF.GERA.WEIGHT > 0) needs a "
              "two-stage detector (SECONDNetIoU, PVRCNN); %s is one-stage", cfg_.model.name.c_str());
    // GERA reads the ROI head's embeddings of the shared ROIs; for PV-RCNN those are the RoI-grid
    // pooling of the scored keypoints (roi_head_features), never detached, as in 3DOD-LSF.
    gera_on_keypoints_ = cfg_.model.name == "PVRCNN";
    LSF_CHECK(lsf_.gera.weight == 0 || !gera_on_keypoints_ || lsf_.gera.detach_bev, "LSF.GERA.DETACH_BEV: False "
              "has no meaning for PVRCNN: its GERA input is the RoI-grid pooling of the keypoints, not the BEV map, "
              "and reaches VSA, the point head and the backbones as in 3DOD-LSF; leave it True");
    LSF_CHECK(!opts.teacher_ckpt.empty(), "LSF alignment (LSF.FCA.WEIGHT %g, LSF.GERA.WEIGHT %g) needs a teacher: "
              "--teacher CKPT (the stage-1 checkpoint; set both weights to 0 for stage 1)", lsf_.fca.weight,
              lsf_.gera.weight);
    Rng init(Rng::from_stream(ctx.opts.seed, 0x15f7eac4e0ull));
    teacher_ = build_detector(cfg_, init);
    nn::load_model_state(opts.teacher_ckpt, teacher_->module(), true);
    freeze_teacher(teacher_->module());
}

StepOutput LsfStep::loss(const std::vector<int64_t>& indices, int epoch, int64_t) {
    auto t0 = Clock::now();
    const size_t K = cands_.size();
    std::vector<Batch> cand(K);
    Batch teacher_batch;
    for (int64_t i : indices) {
        LsfItem item = lsf_item(data_, i, seed_, epoch, cands_, lsf_.candidate_gt == "recount", teacher_ != nullptr);
        for (size_t k = 0; k < K; ++k) cand[k].frames.push_back(std::move(item.candidates[k]));
        if (teacher_) teacher_batch.frames.push_back(std::move(item.teacher));
    }
    times_.data += since(t0);
    std::vector<std::pair<std::string, double>> metrics;
    t0 = Clock::now();
    const int k = select(cand, &metrics);
    times_.selection += since(t0);
    StepOutput out = student_loss(cand[size_t(k)], teacher_ ? &teacher_batch : nullptr);
    out.metrics.insert(out.metrics.end(), metrics.begin(), metrics.end());
    ++epoch_steps_;
    return out;
}

int LsfStep::select(const std::vector<Batch>& cand, std::vector<std::pair<std::string, double>>* metrics) {
    const size_t K = cand.size();
    Selection s;
    if (selection_ == SelectionMode::Random) {
        s = select_random(int(K), selection_rng_, &counts_);
    } else {
        Batch all;  // the K candidate batches as one eval batch (frame-independent in eval mode)
        for (const Batch& b : cand) all.frames.insert(all.frames.end(), b.frames.begin(), b.frames.end());
        student_.module().eval();
        const std::vector<Detections> pred = student_.predict(all);
        student_.module().train();
        std::vector<double> conf(K);
        const size_t B = cand[0].frames.size();
        for (size_t k = 0; k < K; ++k) {
            const std::vector<Detections> pk(pred.begin() + long(k * B), pred.begin() + long((k + 1) * B));
            conf[k] = candidate_confidence(pk, cand[k].gt(), lsf_.selection_iou_thresh);
        }
        s = select_by_confidence(conf, &counts_);
    }
    ++epoch_counts_[size_t(s.selected)];
    epoch_ties_ += s.tie;
    metrics->push_back({"lsf_selected", double(s.selected)});
    metrics->push_back({"lsf_tie", s.tie ? 1.0 : 0.0});
    for (size_t k = 0; k < s.confidence.size(); ++k)
        metrics->push_back({"lsf_conf_" + cands_[k].name, s.confidence[k]});
    return s.selected;
}

StepOutput LsfStep::student_loss(const Batch& student, const Batch* tb) {
    if (!tb) {
        auto t0 = Clock::now();
        StepOutput o{student_.training_loss(student), {}};
        times_.student_forward += since(t0);
        return o;
    }
    const double alpha = lsf_.fca.weight, beta = lsf_.gera.weight;
    const bool pooled_fca = alpha > 0 && fca_mode_ == FcaMode::RoiPooled;
    auto t0 = Clock::now();
    TwoStageDetector& tt = *teacher_->two_stage();
    Rois shared;
    Tensor pooled_t, bev_t, emb_t;
    {
        NoGradGuard ng;
        const TrunkOutput trunk = tt.trunk(*tb);
        shared = tt.sample_rois(tt.proposals(trunk, ProposalMode::train), tb->gt(), teacher_rng_).rois;
        if (alpha > 0 && fca_mode_ == FcaMode::RoiMask) bev_t = trunk.bev();
        // SECOND-IoU: the BEV pooling once for FCA and GERA; PV-RCNN: GERA pools the keypoints
        if (pooled_fca || (beta > 0 && !gera_on_keypoints_)) pooled_t = tt.pool_roi_features(trunk, shared, true);
        if (beta > 0)
            emb_t = tt.roi_embeddings(gera_on_keypoints_ ? tt.roi_head_features(trunk, shared) : pooled_t);
    }
    times_.teacher += since(t0);
    t0 = Clock::now();
    TwoStageDetector& st = *student_.two_stage();
    Tensor fca, gera;
    SharedRoiHook hook;
    hook.on_bev = [&](const Tensor& bev) {
        TrunkOutput s;
        s.rpn.backbone_2d.spatial_features_2d = bev;
        const bool bev_gera = beta > 0 && !gera_on_keypoints_;
        Tensor pooled;  // the student's features on the shared ROIs, differentiable into its map
        if (pooled_fca || bev_gera) pooled = st.pool_roi_features(s, shared, false);
        if (alpha > 0)
            fca = pooled_fca ? fca_roi_pooled(pooled_t, pooled, shared.batch) : fca_roi_mask(bev_t, bev, shared, grid_);
        if (bev_gera)  // DETACH_BEV: pooling the detached map = detaching the pooled features
            gera = gera_loss(st.roi_embeddings(lsf_.gera.detach_bev ? pooled.detach() : pooled), emb_t, shared, gera_);
    };
    if (beta > 0 && gera_on_keypoints_)  // before the student's roi_head: its shared_fc_layer sees these ROIs first
        hook.on_keypoints = [&](const Tensor& coords, const Tensor& features) {
            TrunkOutput s;
            s.point_coords = coords;
            s.point_features = features;
            gera = gera_loss(st.roi_embeddings(st.roi_head_features(s, shared)), emb_t, shared, gera_);
        };
    StepOutput o{student_.training_loss(student, &hook), {}};
    LSF_CHECK(hook.fired, "LSF: the student's forward did not report its backbone_2d stage");
    LSF_CHECK(!hook.on_keypoints || hook.fired_keypoints, "LSF: the student's forward did not report its point_head");
    if (alpha > 0) {
        o.loss.total = o.loss.total + fca * alpha;
        o.loss.terms.push_back({"lsf_fca", fca.item()});
    }
    if (beta > 0) {
        o.loss.total = o.loss.total + gera * beta;
        o.loss.terms.push_back({"lsf_gera", gera.item()});
    }
    o.loss.terms.push_back({"lsf_loss", o.loss.total.item()});
    times_.student_forward += since(t0);
    return o;
}

void LsfStep::before_update() {
    if (teacher_ && !lsf_.teacher.ema_after_step)
        update_teacher(teacher_mode_, teacher_->module(), student_.module(), lsf_.teacher.ema_momentum);
}

void LsfStep::after_update() {
    if (teacher_ && lsf_.teacher.ema_after_step)
        update_teacher(teacher_mode_, teacher_->module(), student_.module(), lsf_.teacher.ema_momentum);
}

void LsfStep::end_epoch(int epoch) {
    if (opts_.log) {
        std::string hist, total;
        for (size_t k = 0; k < cands_.size(); ++k) {
            hist += strprintf("%s%s %lld", k ? ", " : "", cands_[k].name.c_str(), (long long)epoch_counts_[k]);
            total += strprintf("%s%s %lld", k ? ", " : "", cands_[k].name.c_str(), (long long)counts_[k]);
        }
        opts_.log(strprintf("LSF epoch %d: selected %s (run total %s); %lld of %lld iterations decided by a tie%s",
                            epoch + 1, hist.c_str(), total.c_str(), (long long)epoch_ties_, (long long)epoch_steps_,
                            selection_ == SelectionMode::Random ? " (random selection)" : ""));
        if (selection_ == SelectionMode::Confidence && epoch_steps_ > 0 && epoch_ties_ == epoch_steps_)
            opts_.log(strprintf("LSF epoch %d: warning: every selection was a tie (no prediction matched a GT box at "
                                "3-D IoU > %g), so CBS kept the first candidate '%s' and this epoch was Source Only "
                                "training; warm-start from a Source Only checkpoint (--pretrained_model CKPT)",
                                epoch + 1, lsf_.selection_iou_thresh, cands_[0].name.c_str()));
    }
    epoch_counts_.assign(cands_.size(), 0);
    epoch_ties_ = epoch_steps_ = 0;
}

std::vector<std::pair<std::string, Rng*>> LsfStep::rngs() {
    std::vector<std::pair<std::string, Rng*>> r{{"lsf/selection", &selection_rng_}};
    if (teacher_) r.push_back({"lsf/teacher_roi_sampler", &teacher_rng_});
    return r;
}

std::vector<nn::NamedTensor> LsfStep::state() const {
    std::vector<nn::NamedTensor> s{{kCounts, Tensor::from_vector<int64_t>(counts_, {int64_t(counts_.size())})}};
    if (teacher_ && teacher_mode_ == TeacherMode::Ema)
        for (const nn::NamedTensor& t : teacher_->module().state_dict()) s.push_back({kTeacher + t.name, t.tensor});
    return s;
}

void LsfStep::load_state(const std::vector<nn::NamedTensor>& extra, const std::string& path) {
    std::vector<nn::NamedTensor> teacher;
    bool have_counts = false;
    for (const nn::NamedTensor& t : extra) {
        if (t.name == kCounts) {
            LSF_CHECK(t.tensor.dtype() == DType::i64 && t.tensor.numel() == int64_t(counts_.size()),
                      "%s: '%s' is %s, this run has %zu candidates", path.c_str(), kCounts, t.tensor.str().c_str(),
                      counts_.size());
            counts_ = t.tensor.to_vector<int64_t>();
            have_counts = true;
        } else if (t.name.rfind(kTeacher, 0) == 0) {
            teacher.push_back({t.name.substr(std::string(kTeacher).size()), t.tensor});
        }
    }
    LSF_CHECK(have_counts, "%s: no LSF selection counts (not an LSF checkpoint; start LSF training from it with "
              "--pretrained_model instead of --resume)", path.c_str());
    if (teacher_ && teacher_mode_ == TeacherMode::Ema) {
        LSF_CHECK(!teacher.empty(), "%s: no EMA teacher weights (lsf/teacher/...)", path.c_str());
        nn::load_state_dict(teacher_->module(), teacher, true, "checkpoint '" + path + "' (EMA teacher)");
    }
}

StepFactory lsf_step_factory(const LsfTrainOptions& opts) {
    return [opts](const StepContext& ctx) -> std::unique_ptr<TrainStep> {
        return std::make_unique<LsfStep>(ctx, opts);
    };
}

}  // namespace lsf::det
