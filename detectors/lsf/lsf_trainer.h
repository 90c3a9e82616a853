// The LSF teacher-student training step (LSF paper Sec. IV; docs/method.md, one S2 iteration;
// 3DOD-LSF tools/train_utils/train_general_utils.py), plugged into det::train_model as its
// TrainStep: per iteration the loader items (teacher view + K candidates, lsf_data.h), CBS on the
// student (eval mode, no gradient, Detector3D::predict on all candidate batches at once) or a
// uniform draw, the frozen / EMA teacher's TRAIN proposals and 128 sampled ROIs per frame on its
// own RNG stream (the shared ROIs), the student's own training path plus FCA and GERA on the
// shared ROIs, L = L_det + alpha FCA + beta GERA. With alpha = beta = 0 (stage 1) no teacher is
// built or run. Selection counts, the selection and teacher RNG streams and an EMA teacher's
// weights live in the checkpoints.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "detectors/lsf/options.h"
#include "detectors/lsf/views.h"
#include "lib/sparse/grid_info.h"
#include "detectors/train_utils/train_step.h"

namespace lsf::det {

struct LsfTrainOptions {
    std::string teacher_ckpt;  // `lsf train --teacher CKPT`: required when FCA or GERA has a weight
    std::function<void(const std::string&)> log;  // the per-epoch summary lines (none when empty)
};

struct LsfStepTimes {  // wall seconds summed over the steps (lsf bench detector --lsf)
    double data = 0, selection = 0, teacher = 0, student_forward = 0;
};

class LsfStep : public TrainStep {
public:
    LsfStep(const StepContext& ctx, const LsfTrainOptions& opts);
    StepOutput loss(const std::vector<int64_t>& indices, int epoch, int64_t it) override;
    void before_update() override;
    void after_update() override;
    void end_epoch(int epoch) override;
    std::vector<std::pair<std::string, Rng*>> rngs() override;
    std::vector<nn::NamedTensor> state() const override;
    void load_state(const std::vector<nn::NamedTensor>& extra, const std::string& path) override;

    bool uses_teacher() const { return teacher_ != nullptr; }
    Detector3D* teacher() { return teacher_.get(); }
    const std::vector<int64_t>& counts() const { return counts_; }  // selections per candidate, whole run
    const LsfStepTimes& times() const { return times_; }

private:
    int select(const std::vector<Batch>& cands, std::vector<std::pair<std::string, double>>* metrics);
    StepOutput student_loss(const Batch& student, const Batch* teacher);

    const DetectorConfig& cfg_;
    const DetectionDataset& data_;
    Detector3D& student_;
    uint64_t seed_;
    LsfConfig lsf_;
    LsfTrainOptions opts_;
    std::vector<CandidateDensity> cands_;
    SelectionMode selection_;
    FcaMode fca_mode_;
    TeacherMode teacher_mode_;
    GeraOptions gera_;
    bool gera_on_keypoints_ = false;  // PVRCNN: GERA on the RoI-grid pooling of the keypoints
    sparse::GridInfo grid_;  // the BEV map's geometry (FCA roi_mask footprints)
    std::unique_ptr<Detector3D> teacher_;
    Rng selection_rng_, teacher_rng_;
    std::vector<int64_t> counts_, epoch_counts_;
    int64_t epoch_ties_ = 0, epoch_steps_ = 0;
    LsfStepTimes times_;
};

// The factory train_model takes (TrainOptions::step); cfg.lsf must be set.
StepFactory lsf_step_factory(const LsfTrainOptions& opts);

}  // namespace lsf::det
