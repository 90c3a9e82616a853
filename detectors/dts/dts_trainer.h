// The DTS training step (Hu et al., "Density-Insensitive Unsupervised Domain Adaptation on 3D
// Object Detection", CVPR 2023; WoodwindHu/DTS tools/train_utils/train_mt_utils.py,
// SECONDNetIoUMT, NuScenesDatasetMT), plugged into det::train_model as its TrainStep: an unlabelled
// target (DATA_CONFIG_TAR, label files never opened), a mean teacher (EMA of the student,
// MODEL.EMA_MODEL_ALPHA, after each optimizer step) that labels the target frames with its
// predictions (ST3D's rules, detectors/self_training/pseudo_label.h: SELF_TRAIN.SCORE_THRESH
// positive, NEG_THRESH..SCORE_THRESH ignored; made at the epochs of UPDATE_PSEUDO_LABEL /
// UPDATE_PSEUDO_LABEL_INTERVAL) and sees each target frame
// without augmentation, while the student sees it through DATA_CONFIG_TAR's augmentor (random beam
// re-sampling, world flip / rotation / scaling) and trains on the pseudo-labels plus the object
// graph alignment between both networks' proposals (oga.h). An epoch is the target's length (DTS:
// len(target_loader)). SELF_TRAIN.SRC.USE_DATA adds the labelled source's detection loss (with
// USE_GRAD; without it the source batch is only forwarded, as ST3D). The config sections are ST3D's
// DATA_CONFIG_TAR and SELF_TRAIN plus DTS's MODEL keys (dts_schema.h); a config with
// MODEL.EMA_MODEL_ALPHA runs this step, one without it ST3D's. Teacher weights and pseudo-labels
// live in the checkpoints.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "detectors/dts/oga.h"
#include "detectors/self_training/pseudo_label.h"
#include "detectors/train_utils/train_step.h"

namespace lsf::det {

struct DtsTrainOptions {
    std::function<void(const std::string&)> log;  // per-epoch summary lines (none when empty)
    // true: the teacher's proposals are moved by the student's world transform before OGA matches
    // them (the same object in both lists); false: matched as they are, the DTS code's behaviour
    // (its reverse_augmentation does not reach rois_mt). Not a config key; tests compare the two.
    bool map_teacher_proposals = true;
};

class DtsStep : public TrainStep {
public:
    DtsStep(const StepContext& ctx, const DtsTrainOptions& opts);
    ~DtsStep() override;
    int64_t epoch_frames() const override;  // the target's training frames
    StepOutput loss(const std::vector<int64_t>& indices, int epoch, int64_t it) override;
    void after_update() override;
    void end_epoch(int epoch) override;
    std::vector<nn::NamedTensor> state() const override;
    void load_state(const std::vector<nn::NamedTensor>& extra, const std::string& path) override;

    Detector3D& teacher() { return *teacher_; }
    const std::vector<FramePseudoLabels>& pseudo_labels() const { return ps_; }  // per target frame
    int64_t pseudo_label_epoch() const { return ps_epoch_; }

private:
    struct Views;
    void make_pseudo_labels(int epoch);
    bool regenerate_at(int epoch) const;
    Views target_views(const std::vector<int64_t>& frames, int epoch) const;
    FrameData source_item(int64_t q) const;

    const DetectorConfig& cfg_;
    const DetectionDataset& source_;
    Detector3D& student_;
    uint64_t seed_;
    DtsTrainOptions opts_;
    DetectorConfig tar_cfg_;
    std::unique_ptr<DetectionDataset> target_, target_eval_;  // training (augmented) / test mode, no labels
    std::unique_ptr<Detector3D> teacher_;
    OgaOptions oga_;
    double alpha_ = 0.999;
    std::vector<FramePseudoLabels> ps_;
    int64_t ps_epoch_ = -1;  // the epoch whose start made ps_ (-1: none yet)
    int64_t epoch_matched_ = 0, epoch_steps_ = 0;
};

// The factory train_model takes (TrainOptions::step); cfg.data_config_tar must be set.
StepFactory dts_step_factory(const DtsTrainOptions& opts);

}  // namespace lsf::det
