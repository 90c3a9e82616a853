// OpenPCDet's OPTIMIZATION section as a typed struct, and build_optimizer / build_scheduler as in
// tools/train_utils/optimization/__init__.py: 'adam' (Adam, L2 weight decay), 'sgd' (SGD with
// momentum), 'adam_onecycle' (Adam betas (0.9, 0.99) + true weight decay on all parameters + OneCycle).
// Non-onecycle schedules are OpenPCDet's LambdaLR step decay: lr = LR * max(LR_DECAY^k, LR_CLIP / LR)
// after k boundaries of DECAY_STEP_LIST (in epochs, converted to iterations). LR_WARMUP is rejected.
// The apps parse YAML into this struct with visit(); nn/ itself never sees YAML.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "nn/optim/onecycle.h"
#include "nn/optim/optimizer.h"

namespace lsf::nn {

struct OptimizationConfig {
    int batch_size_per_gpu = 4;
    int num_epochs = 80;
    std::string optimizer = "adam_onecycle";
    double lr = 0.003;
    double weight_decay = 0.01;
    double momentum = 0.9;
    std::vector<double> moms{0.95, 0.85};
    double pct_start = 0.4;
    double div_factor = 10;
    std::vector<double> decay_step_list{35, 45};
    double lr_decay = 0.1;
    double lr_clip = 0.0000001;
    bool lr_warmup = false;
    int warmup_epoch = 1;
    double grad_norm_clip = 10;
    std::string precision = "f32";  // f32 | bf16: the training arithmetic of the dense BEV blocks (nn/precision.h)
};

template <class V> void visit(OptimizationConfig& c, V&& v) {
    v("BATCH_SIZE_PER_GPU", c.batch_size_per_gpu);
    v("NUM_EPOCHS", c.num_epochs);
    v("OPTIMIZER", c.optimizer);
    v("LR", c.lr);
    v("WEIGHT_DECAY", c.weight_decay);
    v("MOMENTUM", c.momentum);
    v("MOMS", c.moms);
    v("PCT_START", c.pct_start);
    v("DIV_FACTOR", c.div_factor);
    v("DECAY_STEP_LIST", c.decay_step_list);
    v("LR_DECAY", c.lr_decay);
    v("LR_CLIP", c.lr_clip);
    v("LR_WARMUP", c.lr_warmup);
    v("WARMUP_EPOCH", c.warmup_epoch);
    v("GRAD_NORM_CLIP", c.grad_norm_clip);
    v("PRECISION", c.precision);
}

// Sets the optimizer's lr (and momentum) for iteration `it` (OpenPCDet's accumulated_iter).
class LrSchedule {
public:
    virtual ~LrSchedule() = default;
    virtual void step(int64_t it, Optimizer& opt) const = 0;
};

class OneCycleSchedule : public LrSchedule {
public:
    explicit OneCycleSchedule(OneCycle oc) : one_cycle(oc) {}
    void step(int64_t it, Optimizer& opt) const override { one_cycle.step(it, opt); }
    OneCycle one_cycle;
};

class StepDecaySchedule : public LrSchedule {
public:
    StepDecaySchedule(double lr, std::vector<int64_t> decay_iters, double decay, double clip)
        : lr_(lr), decay_iters_(std::move(decay_iters)), decay_(decay), clip_(clip) {}
    void step(int64_t it, Optimizer& opt) const override;

private:
    double lr_;
    std::vector<int64_t> decay_iters_;
    double decay_, clip_;
};

std::unique_ptr<Optimizer> build_optimizer(ParamStore& store, const OptimizationConfig& cfg);
std::unique_ptr<LrSchedule> build_scheduler(const OptimizationConfig& cfg, int64_t iters_per_epoch);

}  // namespace lsf::nn
