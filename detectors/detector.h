// The detector interface the commands and trainers use (OpenPCDet's Detector3DTemplate seen from
// tools/: build_network by MODEL.NAME, a training loss with named terms, predictions after
// post-processing). SECONDNet and SECONDNetIoU are the two variants (detectors/second_net*.h).
// Both entry points take an optional StageObserver (detectors/stage_observer.h: per-stage timings
// and taps of the intermediate tensors); two-stage detectors expose their stages through
// two_stage() (detectors/two_stage.h).
#pragma once
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "detectors/config/schema.h"
#include "detectors/datasets/dataset.h"
#include "detectors/model_utils/post_processing.h"
#include "detectors/stage_observer.h"
#include "lib/core/rng.h"
#include "nn/module.h"
#include "nn/fused/pyramid.h"
#include "nn/precision.h"

namespace lsf::det {

class TwoStageDetector;

struct LossTerms {
    Tensor total;                                       // scalar, differentiable
    std::vector<std::pair<std::string, double>> terms;  // rpn_loss_cls, rpn_loss_loc, ... (OpenPCDet tb_dict names)
};

class Detector3D {
public:
    virtual ~Detector3D() = default;
    virtual nn::Module& module() = 0;
    // Training-mode forward + loss of a batch (the module must be in train mode).
    virtual LossTerms training_loss(const Batch& batch, StageObserver* observer = nullptr) = 0;
    // Eval-mode forward (no gradient recorded) + post-processing, one Detections per frame; the
    // module must be in eval mode (checked).
    virtual std::vector<Detections> predict(const Batch& batch, StageObserver* observer = nullptr) = 0;
    // Named RNG streams the model owns (saved in checkpoints for exact resumption).
    virtual std::vector<std::pair<std::string, Rng*>> rngs() { return {}; }
    // The two-stage API (trunk, proposals, ROI sampling, ROI features), nullptr for one-stage detectors.
    virtual TwoStageDetector* two_stage() { return nullptr; }
    // The arithmetic of predict (nn/precision.h; f32 by default; training: set_train_precision). bf16 throws
    // lsf::Error naming the missing CPU feature on CPUs without AVX512_BF16, and for detectors
    // without a bf16 path.
    virtual void set_inference_precision(nn::Precision p) {
        LSF_CHECK(p == nn::Precision::f32, "this detector has no %s inference path", nn::precision_name(p));
    }
    virtual nn::Precision inference_precision() const { return nn::Precision::f32; }
    // int8 (docs/performance.md, "int8 inference"): f32 eval forwards of `batches` (the module in eval
    // mode) that record the BEV backbone's activation ranges, merged by max: the calibration that
    // set_inference_precision(int8) then needs. The weights are quantised at the first int8 forward.
    virtual void calibrate_int8(const std::vector<const Batch*>& batches) {
        (void)batches;
        LSF_FAIL("this detector has no int8 inference path");
    }
    // The calibration (null: none; set_int8_calibration: one saved before, e.g. for the same model).
    virtual const nn::Int8Calibration* int8_calibration() const { return nullptr; }
    virtual void set_int8_calibration(const nn::Int8Calibration& c) {
        (void)c;
        LSF_FAIL("this detector has no int8 inference path");
    }
    // The arithmetic of training forwards and backwards (OPTIMIZATION.PRECISION): bf16 runs the BEV
    // backbone's training chains in bf16 mixed precision (f32 weights, gradients and optimizer;
    // docs/performance.md, "bf16 training"). Throws as set_inference_precision does.
    virtual void set_train_precision(nn::Precision p) {
        LSF_CHECK(p == nn::Precision::f32, "this detector has no %s training path", nn::precision_name(p));
    }
    virtual nn::Precision train_precision() const { return nn::Precision::f32; }
};

// MODEL.NAME: SECONDNet or SECONDNetIoU. Weights are initialised from rng.
std::unique_ptr<Detector3D> build_detector(const DetectorConfig& cfg, Rng& rng);

// A trained detector from a checkpoint written by train_model: the config it carries (or the one
// at cfg_path when given), then overrides (`--set K=V`), validated; the weights (strict: every
// parameter present with its shape); eval mode. Errors name the checkpoint.
struct LoadedDetector {
    DetectorConfig cfg;
    std::unique_ptr<Detector3D> det;
};
LoadedDetector load_detector(const std::string& ckpt_path, const std::string& cfg_path = "",
                             const std::vector<std::string>& overrides = {});
// The resolved config text a checkpoint carries ("" when it has none).
std::string checkpoint_config_text(const std::string& ckpt_path);

}  // namespace lsf::det
