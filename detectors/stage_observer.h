// Stage observer of the detectors' forward passes: Detector3D::predict / training_loss and the
// two-stage API call on_stage_begin / on_stage_end around every stage of their composition (vfe,
// backbone_3d, map_to_bev, backbone_2d, dense_head, proposal_layer, roi_sampling, roi_head,
// post_processing, loss), and hand the stage's outputs to on_stage_end as named taps (OpenPCDet's
// batch_dict keys: voxel_features, x_conv1..4, spatial_features, spatial_features_2d, cls_preds, ...).
// Without an observer (nullptr) a stage costs one pointer test. StageTimer is the timing observer
// of `lsf test` and `lsf bench detector`.
#pragma once
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "lib/core/tensor.h"

namespace lsf::det {

struct Rois;

// What a stage produced, valid during on_stage_end only (pointers into the detector's output
// structs; copy a Tensor handle to keep it: it shares storage and keeps its autograd graph).
struct StageTap {
    std::vector<std::pair<const char*, const Tensor*>> tensors;  // in the stage's order; a tensor the
                                                                 // model lacks is undefined (dir_cls_preds)
    const Rois* rois = nullptr;  // the ROIs of proposal_layer, roi_sampling and roi_head
    const Tensor* find(const std::string& name) const;  // nullptr when the stage has no such tap
};

class StageObserver {
public:
    virtual ~StageObserver() = default;
    virtual void on_stage_begin(const char* stage) {}
    virtual void on_stage_end(const char* stage, const StageTap& tap) {}
};

// The detectors' side of the hook (no-ops without an observer).
inline void begin_stage(StageObserver* o, const char* stage) {
    if (o) o->on_stage_begin(stage);
}
inline void end_stage(StageObserver* o, const char* stage,
                      std::initializer_list<std::pair<const char*, const Tensor*>> taps = {},
                      const Rois* rois = nullptr) {
    if (o) o->on_stage_end(stage, StageTap{taps, rois});
}

// Wall time per stage summed over every call, stages in first-seen order. Nested stages are
// timed each on its own (a stack of start times).
class StageTimer : public StageObserver {
public:
    void on_stage_begin(const char* stage) override;
    void on_stage_end(const char* stage, const StageTap& tap) override;
    const std::vector<std::pair<std::string, double>>& stages() const { return stages_; }  // seconds
    double total() const;  // sum over the stages
    void clear() { stages_.clear(), open_.clear(); }

private:
    std::vector<std::pair<std::string, double>> stages_;
    std::vector<double> open_;  // start times of the stages begun and not ended
};

}  // namespace lsf::det
