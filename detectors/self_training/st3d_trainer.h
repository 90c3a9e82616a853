// The ST3D self-training step (Yang et al., CVPR 2021; CVMI-Lab/ST3D tools/train_utils/
// train_st_utils.py train_model_st / train_one_epoch_st, pcdet/utils/self_training_utils.py),
// plugged into det::train_model as its TrainStep when a config has SELF_TRAIN + DATA_CONFIG_TAR
// (docs/self_training.md). An epoch iterates over the target's training frames. At the start of a
// pseudo-label epoch the current model (eval mode) predicts every target frame; the score rules
// and the memory ensemble against the previous round make the new pseudo-labels, written to
// RUN/ps_label/ps_label_eE.txt. Each iteration trains on target frames with their pseudo-labels
// (augmented with the DATA_CONFIG_TAR augmentations, widened by PROG_AUG) and, with SRC.USE_DATA,
// on a source batch. Target label files are never opened. Checkpoints record which pseudo-label
// file (epoch and fingerprint) the run trained with; --resume reloads it and refuses a changed one.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "detectors/self_training/pseudo_label.h"
#include "detectors/train_utils/train_step.h"

namespace lsf::det {

struct St3dTrainOptions {
    std::function<void(const std::string&)> log;  // pseudo-label rounds and reloads (stderr when empty)
};

class St3dStep : public TrainStep {
public:
    St3dStep(const StepContext& ctx, const St3dTrainOptions& opts);
    int64_t epoch_frames() const override;
    StepOutput loss(const std::vector<int64_t>& indices, int epoch, int64_t it) override;
    std::vector<nn::NamedTensor> state() const override;
    void load_state(const std::vector<nn::NamedTensor>& extra, const std::string& path) override;

    const PseudoLabelSet& pseudo_labels() const { return labels_; }  // the round in use
    const DetectionDataset& target() const { return *tar_train_; }
    // RUN/ps_label/ps_label_e<epoch>.txt
    static std::string label_path(const std::string& out_dir, int epoch);
    // The target's config: cfg with DATA_CONFIG = DATA_CONFIG_TAR, its augmentation ranges
    // widened `prog_aug_level` times.
    static DetectorConfig target_config(const DetectorConfig& cfg, int prog_aug_level);

private:
    void log(const std::string& s) const;
    void ensure_pseudo_labels(int epoch);
    PseudoLabelSet generate(int epoch, const PseudoLabelSet* previous);
    void adopt(PseudoLabelSet s, const std::string& path, const char* how);
    void load_recorded(int before_epoch);
    void set_aug_level(int level);
    FrameData target_item(int64_t i, int epoch) const;
    FrameData source_item(int64_t q) const;

    DetectorConfig cfg_;
    SelfTrainConfig st_;
    const TrainOptions& opts_;
    const DetectionDataset& src_;
    Detector3D& model_;
    St3dTrainOptions o_;
    std::string tar_root_;
    std::unique_ptr<DetectionDataset> tar_train_, tar_eval_;
    int aug_level_ = -1;
    PseudoLabelSet labels_;       // epoch -1 = none yet
    uint64_t labels_hash_ = 0;    // file_fingerprint of its file
    int recorded_epoch_ = -1;     // from the resumed checkpoint: the round it trained with
    uint64_t recorded_hash_ = 0;
    std::string recorded_ckpt_;
};

StepFactory st3d_step_factory(const St3dTrainOptions& opts);

}  // namespace lsf::det
