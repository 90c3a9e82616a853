// DtsStep: see dts_trainer.h. One iteration (DTS train_one_epoch_mt + model_fn_decorator_for_mt):
// the batch's target frames as (student view, teacher view); the teacher's TRAIN proposals and
// their ROI-head embeddings (no gradient); the student's training loss on the pseudo-labels with
// the object graph alignment computed from inside its forward, right after its proposal layer
// (DTS SECONDHeadMT pools its own proposals, rois_mt, before sampling the training ROIs); the
// optional source loss; after the optimizer step the EMA update of the teacher.
#include "detectors/dts/dts_trainer.h"

#include <algorithm>
#include <filesystem>

#include "detectors/config/config.h"
#include "detectors/lsf/teacher.h"
#include "detectors/self_training/st3d_trainer.h"
#include "detectors/train_utils/train_utils.h"
#include "detectors/two_stage.h"
#include "lib/autograd/autograd.h"
#include "lib/core/check.h"
#include "lib/ops/ops.h"
#include "nn/checkpoint.h"

namespace lsf::det {
namespace {

const char* kTeacher = "dts/teacher/";
const char* kPsEpoch = "dts/pseudo_label_epoch";
const char* kPsCounts = "dts/pseudo_label_counts";
const char* kPsBoxes = "dts/pseudo_label_boxes";
const char* kPsLabels = "dts/pseudo_label_labels";
const char* kPsScores = "dts/pseudo_label_scores";
constexpr uint64_t kTargetStream = 0xd75a7e7ull, kSourceStream = 0xd755ec5ull;

// The proposals' first count[b] rows of frame b: boxes moved by the student's global augmentation
// `g` (identity for the student itself), scores, and the matching rows of the embeddings.
OgaObjects frame_objects(const Rois& r, const Tensor& emb, int64_t b, const augment::GlobalParams* g) {
    OgaObjects o;
    const int64_t n = r.count[size_t(b)];
    std::vector<Box3D> boxes;
    for (int64_t i = 0; i < n; ++i) {
        const float* p = r.box(b, i);
        boxes.push_back(Box3D{p[0], p[1], p[2], p[3], p[4], p[5], p[6]});
        o.scores.push_back(r.scores[size_t(b * r.num_rois + i)]);
    }
    if (g) augment::apply_global(*g, &boxes);
    for (const Box3D& x : boxes)
        o.boxes.insert(o.boxes.end(), {float(x.x), float(x.y), float(x.z), float(x.l), float(x.w), float(x.h),
                                       float(x.yaw)});
    o.features = slice(emb, 0, b * r.num_rois, b * r.num_rois + n);
    return o;
}

// The student's BEV map and, once its proposal layer has run, the OGA loss.
class OgaHook : public StageObserver {
public:
    std::function<void(const Tensor& bev, const Rois& proposals)> on_proposals;
    bool fired = false;
    void on_stage_end(const char* stage, const StageTap& tap) override {
        const std::string s(stage);
        if (s == "backbone_2d") {
            const Tensor* bev = tap.find("spatial_features_2d");
            LSF_CHECK(bev != nullptr && bev->defined(), "DTS: the student's backbone_2d gave no spatial_features_2d");
            bev_ = *bev;
        } else if (s == "proposal_layer" && !fired) {
            LSF_CHECK(tap.rois != nullptr && bev_.defined(), "DTS: the student's proposal layer reported no ROIs");
            on_proposals(bev_, *tap.rois);
            fired = true;
        }
    }

private:
    Tensor bev_;
};

}  // namespace

struct DtsStep::Views {
    Batch student, teacher;
    std::vector<augment::GlobalParams> global;  // the student's world transform per frame
};

DtsStep::DtsStep(const StepContext& ctx, const DtsTrainOptions& opts)
    : cfg_(ctx.cfg), source_(ctx.data), student_(ctx.model), seed_(ctx.opts.seed), opts_(opts) {
    LSF_CHECK(cfg_.data_config_tar && cfg_.self_train && cfg_.model.mean_teacher.ema_model_alpha,
              "DTS training: config %s needs DATA_CONFIG_TAR, SELF_TRAIN and MODEL.EMA_MODEL_ALPHA",
              cfg_.source_file.c_str());
    LSF_CHECK(student_.two_stage() != nullptr, "DTS: %s is not a two-stage detector", cfg_.model.name.c_str());
    const MeanTeacherModelConfig& mt = cfg_.model.mean_teacher;
    alpha_ = *mt.ema_model_alpha;
    if (mt.consistency_loss) {
        oga_.inter_graph_weight = mt.consistency_loss->inter_graph_loss_weight;
        oga_.glr_weight = mt.consistency_loss->glr_loss_weight;
        oga_.object_weight = mt.consistency_loss->object_loss_weight;
    } else {  // DTS: no CONSISTENCY_LOSS weights, no graph loss
        oga_.inter_graph_weight = oga_.object_weight = 0;
    }
    oga_.match_iou = mt.inter_graph_threshold.value_or(0.7);  // DTS's get() default
    oga_.temperature = mt.temperature.value_or(13.0);
    oga_.reweight = mt.graph_matrix_reweight.value_or(true);

    tar_cfg_ = St3dStep::target_config(cfg_, 0);  // DATA_CONFIG = DATA_CONFIG_TAR (no curriculum in DTS)
    const std::string& root = tar_cfg_.data_config.data_path;
    LSF_CHECK(std::filesystem::is_directory(root), "%s: DATA_CONFIG_TAR.DATA_PATH '%s' is not a folder (set it with "
              "--set DATA_CONFIG_TAR.DATA_PATH=ROOT)", config_origin(cfg_, "DATA_CONFIG_TAR.DATA_PATH").c_str(),
              root.c_str());
    target_ = std::make_unique<DetectionDataset>(tar_cfg_, root, true, "", false);  // label files never opened
    // The teacher labels the target in test mode (DTS: target_loader.dataset.eval()), on its training split.
    target_eval_ = std::make_unique<DetectionDataset>(tar_cfg_, root, false, tar_cfg_.data_config.data_split.train, false);
    LSF_CHECK(target_eval_->size() == target_->size(), "DTS target %s: %lld frames in test mode, %lld in training",
              root.c_str(), (long long)target_eval_->size(), (long long)target_->size());
    LSF_CHECK(target_->size() > 0, "DTS: the target training split of %s is empty", root.c_str());
    LSF_CHECK(!target_->gt_sampling(), "%s: gt_sampling needs labels; disable it for the target",
              config_origin(cfg_, "DATA_CONFIG_TAR.DATA_AUGMENTOR").c_str());
    int world = 0;
    for (const AugmentorStep& s : target_->augmentor()->steps()) {
        world += s.kind == AugmentorStep::Kind::World;
        LSF_CHECK(s.kind == AugmentorStep::Kind::World || s.kind == AugmentorStep::Kind::BeamDownsample ||
                  s.kind == AugmentorStep::Kind::BeamUpsample, "%s (%s): the DTS student view supports beam "
                  "re-sampling and world augmentations only (DTS disables the object ones for the target: "
                  "DISABLE_AUG_LIST)", s.where.c_str(), s.name.c_str());
    }
    LSF_CHECK(world <= 1, "%s: list random_world_flip, random_world_rotation, random_world_scaling in that order (one "
              "world transform, which moves the teacher's proposals into the student's frame)", config_origin(cfg_, "DATA_CONFIG_TAR.DATA_AUGMENTOR").c_str());
    ps_.assign(size_t(target_->size()), FramePseudoLabels{});
    // The teacher starts as the student (after --pretrained_model, as DTS loads it into both).
    Rng init(Rng::from_stream(seed_, 0xd757eac4ull));
    teacher_ = build_detector(cfg_, init);
    nn::load_state_dict(teacher_->module(), student_.module().state_dict(), true, "the DTS student");
    freeze_teacher(teacher_->module());
}

DtsStep::~DtsStep() = default;

int64_t DtsStep::epoch_frames() const { return target_->size(); }

bool DtsStep::regenerate_at(int epoch) const { return is_pseudo_label_epoch(*cfg_.self_train, epoch); }

void DtsStep::make_pseudo_labels(int epoch) {
    const int B = std::max(1, cfg_.optimization.batch_size_per_gpu);
    const SelfTrainConfig& s = *cfg_.self_train;
    int64_t pos = 0, ign = 0;
    for (int64_t first = 0; first < target_eval_->size(); first += B) {
        Batch batch;
        std::vector<int64_t> ids;
        for (int64_t j = first; j < std::min<int64_t>(first + B, target_eval_->size()); ++j) {
            FrameData f = target_eval_->get_item(j, seed_, epoch);  // test mode: no augmentation, no shuffle
            if (f.voxels.num_voxels == 0) {
                ps_[size_t(j)] = FramePseudoLabels{};  // nothing to see
                continue;
            }
            batch.frames.push_back(std::move(f));
            ids.push_back(j);
        }
        if (batch.frames.empty()) continue;
        const std::vector<Detections> pred = teacher_->predict(batch);
        for (size_t b = 0; b < ids.size(); ++b) {
            FramePseudoLabels p = pseudo_labels_from_detections(pred[b], s.score_thresh, s.neg_thresh);
            for (const PseudoBox& x : p) (x.label > 0 ? pos : ign) += 1;
            ps_[size_t(ids[b])] = std::move(p);
        }
    }
    ps_epoch_ = epoch;
    if (opts_.log)
        opts_.log(strprintf("DTS epoch %d: pseudo-labels from the teacher on %lld target frames: %lld positive "
                            "(score >= SCORE_THRESH), %lld ignored", epoch + 1, (long long)target_->size(),
                            (long long)pos, (long long)ign));
}

DtsStep::Views DtsStep::target_views(const std::vector<int64_t>& frames, int epoch) const {
    Views v;
    for (int64_t j0 : frames) {
        Rng rng = DetectionDataset::item_rng(j0, seed_ ^ kTargetStream, epoch);
        struct Item {
            FrameData student, teacher;
            augment::GlobalParams global;
        };
        auto make = [&](int64_t j, Rng& r) {
            const std::string what = "target frame " + target_->frame_id(j);
            augment::AugFrame a = target_->load_frame(j);  // no boxes: the label files are not read
            for (const PseudoBox& p : ps_[size_t(j)]) {  // ignored ones travel as "ignored:Car" (label -k)
                a.boxes.push_back(p.box);
                a.names.push_back((p.label > 0 ? "" : kIgnoredNamePrefix) + cfg_.class_names[size_t(std::abs(p.label) - 1)]);
            }
            augment::AugFrame t = a;  // DTS: the teacher's view is not augmented
            Item it;
            for (const AugmentorStep& s : target_->augmentor()->steps()) {
                if (s.kind == AugmentorStep::Kind::World) {
                    it.global = augment::draw_global(s.world, r);
                    augment::apply_global(it.global, &a);
                } else {
                    apply_step(s, nullptr, r, &a);
                }
            }
            it.student = target_->finish_frame(std::move(a), r, what + " (student)");
            it.teacher = target_->finish_frame(std::move(t), r, what + " (teacher)");
            return it;
        };
        auto empty = [](const Item& it) {
            return it.student.voxels.num_voxels == 0 || it.teacher.voxels.num_voxels == 0;
        };
        Item it = target_->replace_empty(j0, rng, make, empty);
        v.student.frames.push_back(std::move(it.student));
        v.teacher.frames.push_back(std::move(it.teacher));
        v.global.push_back(it.global);
    }
    return v;
}

FrameData DtsStep::source_item(int64_t q) const {  // the source cycled in shuffled passes (ST3D's DataReader)
    const int64_t n = source_.size(), pass = q / n;
    const std::vector<int64_t> order = Rng::from_stream(seed_ ^ kSourceStream, uint64_t(pass)).permutation(n);
    return source_.get_item(order[size_t(q % n)], seed_ ^ kSourceStream, pass);
}

StepOutput DtsStep::loss(const std::vector<int64_t>& indices, int epoch, int64_t it) {
    if (ps_epoch_ < 0 || (regenerate_at(epoch) && ps_epoch_ != epoch)) make_pseudo_labels(epoch);
    const SelfTrainConfig& st = *cfg_.self_train;
    const std::vector<int64_t>& frames = indices;  // target frames (epoch_frames)
    Views v = target_views(frames, epoch);

    TwoStageDetector& tt = *teacher_->two_stage();
    Rois tprop;
    Tensor temb;
    {
        NoGradGuard ng;
        const TrunkOutput trunk = tt.trunk(v.teacher);
        tprop = tt.proposals(trunk, ProposalMode::train);
        temb = tt.roi_embeddings(tt.roi_head_features(trunk, tprop));
    }
    std::vector<OgaObjects> teacher_objs;
    for (int64_t b = 0; b < tprop.batch; ++b)
        teacher_objs.push_back(frame_objects(tprop, temb, b, opts_.map_teacher_proposals ? &v.global[size_t(b)] : nullptr));

    TwoStageDetector& st2 = *student_.two_stage();
    OgaTerms oga;
    OgaHook hook;
    hook.on_proposals = [&](const Tensor& bev, const Rois& props) {
        TrunkOutput s;
        s.rpn.backbone_2d.spatial_features_2d = bev;
        const Tensor emb = st2.roi_embeddings(st2.roi_head_features(s, props));
        std::vector<OgaObjects> student_objs;
        for (int64_t b = 0; b < props.batch; ++b) student_objs.push_back(frame_objects(props, emb, b, nullptr));
        oga = oga_loss(student_objs, teacher_objs, oga_);
    };
    StepOutput out{student_.training_loss(v.student, &hook), {}};
    LSF_CHECK(hook.fired, "DTS: the student's forward did not report its proposal layer");
    LossTerms& l = out.loss;
    l.total = mul_scalar(add(l.total, oga.loss), st.tar.loss_weight);
    l.terms.push_back({"dts_inter_graph", oga.inter_graph});
    l.terms.push_back({"dts_glr", oga.glr});
    l.terms.push_back({"dts_object", oga.object});
    l.terms.push_back({"dts_oga", oga.loss.item()});
    if (st.src.use_data) {  // SELF_TRAIN.SRC.USE_DATA: the labelled source's detection loss as well
        Batch src;
        const int64_t B = cfg_.optimization.batch_size_per_gpu;
        for (size_t b = 0; b < indices.size(); ++b) src.frames.push_back(source_item(it * B + int64_t(b)));
        if (st.src.use_grad) {
            const LossTerms ls = student_.training_loss(src);
            l.total = add(l.total, mul_scalar(ls.total, st.src.loss_weight));
            l.terms.push_back({"dts_src_loss", ls.total.item()});
        } else {  // SRC.USE_GRAD False (ST3D's meaning): forwarded (BatchNorm statistics), no gradient
            NoGradGuard ng;
            l.terms.push_back({"dts_src_loss", student_.training_loss(src).total.item()});
        }
    }
    l.terms.push_back({"dts_loss", l.total.item()});
    double pos = 0, ign = 0;
    for (const FrameData& f : v.student.frames)
        for (int lab : f.gt.labels) (lab > 0 ? pos : ign) += 1;
    out.metrics.push_back({"dts_matched", double(oga.matched)});
    out.metrics.push_back({"dts_pos_ps_bbox", pos / double(frames.size())});
    out.metrics.push_back({"dts_ign_ps_bbox", ign / double(frames.size())});
    epoch_matched_ += oga.matched;
    ++epoch_steps_;
    return out;
}

void DtsStep::after_update() { ema_update(teacher_->module(), student_.module(), alpha_); }

void DtsStep::end_epoch(int epoch) {
    if (opts_.log)
        opts_.log(strprintf("DTS epoch %d: %lld steps, %lld matched student-teacher proposal pairs in the object graphs "
                            "(pseudo-labels from epoch %lld)", epoch + 1, (long long)epoch_steps_,
                            (long long)epoch_matched_, (long long)ps_epoch_ + 1));
    epoch_matched_ = epoch_steps_ = 0;
}

std::vector<nn::NamedTensor> DtsStep::state() const {
    std::vector<nn::NamedTensor> s;
    for (const nn::NamedTensor& t : teacher_->module().state_dict()) s.push_back({kTeacher + t.name, t.tensor});
    std::vector<int64_t> counts;
    std::vector<double> boxes;  // Box3D holds doubles: kept exactly
    std::vector<float> scores;
    std::vector<int64_t> labels;
    for (const FramePseudoLabels& f : ps_) {
        counts.push_back(int64_t(f.size()));
        for (const PseudoBox& p : f) {
            boxes.insert(boxes.end(), {p.box.x, p.box.y, p.box.z, p.box.l, p.box.w, p.box.h, p.box.yaw});
            scores.push_back(p.score);
            labels.push_back(p.label);
        }
    }
    // One padding entry each, so no record is empty (a frame count of 0 boxes is common early on).
    boxes.insert(boxes.end(), 7, 0.0);
    scores.push_back(0.f);
    labels.push_back(0);
    const int64_t g = int64_t(labels.size());
    s.push_back({kPsEpoch, Tensor::from_vector<int64_t>({ps_epoch_}, {1})});
    s.push_back({kPsCounts, Tensor::from_vector<int64_t>(counts, {int64_t(counts.size())})});
    s.push_back({kPsBoxes, Tensor::from_vector<double>(boxes, {g, 7})});
    s.push_back({kPsLabels, Tensor::from_vector<int64_t>(labels, {g})});
    s.push_back({kPsScores, Tensor::from_vector<float>(scores, {g})});
    return s;
}

void DtsStep::load_state(const std::vector<nn::NamedTensor>& extra, const std::string& path) {
    std::vector<nn::NamedTensor> teacher;
    const Tensor *epoch = nullptr, *counts = nullptr, *boxes = nullptr, *labels = nullptr, *scores = nullptr;
    for (const nn::NamedTensor& t : extra) {
        if (t.name.rfind(kTeacher, 0) == 0) teacher.push_back({t.name.substr(std::string(kTeacher).size()), t.tensor});
        if (t.name == kPsEpoch) epoch = &t.tensor;
        if (t.name == kPsCounts) counts = &t.tensor;
        if (t.name == kPsBoxes) boxes = &t.tensor;
        if (t.name == kPsLabels) labels = &t.tensor;
        if (t.name == kPsScores) scores = &t.tensor;
    }
    LSF_CHECK(!teacher.empty() && epoch && counts && boxes && labels && scores, "%s: not a DTS checkpoint (no "
              "dts/teacher/... or dts/pseudo_label_... records; start DTS from it with --pretrained_model instead of "
              "--resume)", path.c_str());
    nn::load_state_dict(teacher_->module(), teacher, true, "checkpoint '" + path + "' (DTS teacher)");
    const std::vector<int64_t> c = counts->to_vector<int64_t>();
    LSF_CHECK(int64_t(c.size()) == target_->size(), "%s: pseudo-labels for %zu target frames, the target has %lld",
              path.c_str(), c.size(), (long long)target_->size());
    const std::vector<double> bx = boxes->to_vector<double>();
    const std::vector<float> sc = scores->to_vector<float>();
    const std::vector<int64_t> lb = labels->to_vector<int64_t>();
    int64_t total = 0;
    for (int64_t n : c) total += n;
    LSF_CHECK(int64_t(lb.size()) == total + 1 && int64_t(sc.size()) == total + 1 && int64_t(bx.size()) == 7 * (total + 1),
              "%s: pseudo-label records disagree with their counts", path.c_str());
    size_t at = 0;
    for (size_t j = 0; j < c.size(); ++j) {
        FramePseudoLabels& f = ps_[j];
        f.clear();
        for (int64_t g = 0; g < c[j]; ++g, ++at) {
            const double* b = bx.data() + at * 7;
            PseudoBox p;
            p.box = Box3D{b[0], b[1], b[2], b[3], b[4], b[5], b[6]};
            p.label = int(lb[at]);
            p.score = sc[at];
            f.push_back(p);
        }
    }
    ps_epoch_ = epoch->to_vector<int64_t>()[0];
}

StepFactory dts_step_factory(const DtsTrainOptions& opts) {
    return [opts](const StepContext& ctx) -> std::unique_ptr<TrainStep> {
        return std::make_unique<DtsStep>(ctx, opts);
    };
}

}  // namespace lsf::det
