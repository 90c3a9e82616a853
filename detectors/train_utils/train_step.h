// The pluggable step of the training loop (train_utils.h): what one iteration computes on its
// frames, so exact resume, the NaN stop, progress, metrics.csv and checkpoints stay one
// implementation for plain training (PlainStep: DetectionDataset items -> Detector3D::training_loss,
// OpenPCDet train_one_epoch) and the LSF teacher-student step (detectors/lsf/lsf_trainer.h).
// A step may own RNG streams and extra state; both go into every checkpoint and come back on resume.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "detectors/datasets/dataset.h"
#include "detectors/detector.h"

namespace lsf::det {

struct TrainOptions;

struct StepOutput {
    LossTerms loss;                                       // total (differentiable) and its named terms
    std::vector<std::pair<std::string, double>> metrics;  // side columns of metrics.csv (after the terms)
};

struct StepContext {  // what train_model hands a step; valid for the whole run
    const DetectorConfig& cfg;  // resolved (epochs, batch size)
    const TrainOptions& opts;
    const DetectionDataset& data;
    Detector3D& model;          // the trained model, in train mode
};

class TrainStep {
public:
    virtual ~TrainStep() = default;
    // The frames one epoch iterates over (indices 0..n-1 handed to loss); -1: the dataset's.
    virtual int64_t epoch_frames() const { return -1; }
    // The loss of one iteration on the dataset frames `indices` of `epoch` (0-based); `it` is the
    // total iteration. The model is in train mode before and must be after.
    virtual StepOutput loss(const std::vector<int64_t>& indices, int epoch, int64_t it) = 0;
    virtual void before_update() {}  // after backward and clipping, before optimizer.step()
    virtual void after_update() {}   // after optimizer.step()
    virtual void end_epoch(int epoch) {}  // after the epoch's last step, before its checkpoint
    // Named RNG streams and tensors saved in checkpoints ("rng/<name>", "extra/<name>").
    virtual std::vector<std::pair<std::string, Rng*>> rngs() { return {}; }
    virtual std::vector<nn::NamedTensor> state() const { return {}; }
    // On resume, the checkpoint's extra tensors (`path` names it in errors).
    virtual void load_state(const std::vector<nn::NamedTensor>& extra, const std::string& path) {}
};

using StepFactory = std::function<std::unique_ptr<TrainStep>(const StepContext&)>;

// Plain training: a batch of get_item(i, seed, epoch) frames through model.training_loss.
class PlainStep : public TrainStep {
public:
    PlainStep(const StepContext& ctx, uint64_t seed) : data_(ctx.data), model_(ctx.model), seed_(seed) {}
    StepOutput loss(const std::vector<int64_t>& indices, int epoch, int64_t it) override;

private:
    const DetectionDataset& data_;
    Detector3D& model_;
    uint64_t seed_;
};

}  // namespace lsf::det
