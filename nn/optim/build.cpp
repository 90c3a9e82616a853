// build_optimizer / build_scheduler (see build.h), mirroring OpenPCDet's optimization/__init__.py.
#include "nn/optim/build.h"

#include <algorithm>

namespace lsf::nn {

void StepDecaySchedule::step(int64_t it, Optimizer& opt) const {
    double factor = 1.0;
    for (int64_t d : decay_iters_)
        if (it >= d) factor *= decay_;
    opt.set_lr(lr_ * std::max(factor, clip_ / lr_));
}

std::unique_ptr<Optimizer> build_optimizer(ParamStore& store, const OptimizationConfig& cfg) {
    if (cfg.optimizer == "adam") return std::make_unique<Adam>(store, cfg.lr, 0.9, 0.999, 1e-8, cfg.weight_decay);
    if (cfg.optimizer == "sgd") return std::make_unique<SGD>(store, cfg.lr, cfg.momentum, cfg.weight_decay);
    if (cfg.optimizer == "adam_onecycle")  // lr / beta1 are set by the OneCycle schedule every step
        return std::make_unique<AdamW>(store, cfg.lr / cfg.div_factor, cfg.moms.at(0), 0.99, 1e-8, cfg.weight_decay);
    LSF_FAIL("OPTIMIZATION.OPTIMIZER '%s' is not one of adam, sgd, adam_onecycle", cfg.optimizer.c_str());
}

std::unique_ptr<LrSchedule> build_scheduler(const OptimizationConfig& cfg, int64_t iters_per_epoch) {
    LSF_CHECK(iters_per_epoch > 0 && cfg.num_epochs > 0, "build_scheduler: %lld iterations x %d epochs",
              (long long)iters_per_epoch, cfg.num_epochs);
    const int64_t total = iters_per_epoch * cfg.num_epochs;
    if (cfg.optimizer == "adam_onecycle") {
        LSF_CHECK(cfg.moms.size() == 2, "OPTIMIZATION.MOMS needs 2 values, got %zu", cfg.moms.size());
        return std::make_unique<OneCycleSchedule>(
            OneCycle(total, cfg.lr, cfg.moms[0], cfg.moms[1], cfg.div_factor, cfg.pct_start));
    }
    LSF_CHECK(!cfg.lr_warmup, "OPTIMIZATION.LR_WARMUP True is not supported (OpenPCDet's CosineWarmupLR)");
    std::vector<int64_t> decay_iters;
    for (double e : cfg.decay_step_list) decay_iters.push_back(int64_t(e * double(iters_per_epoch)));
    return std::make_unique<StepDecaySchedule>(cfg.lr, decay_iters, cfg.lr_decay, cfg.lr_clip);
}

}  // namespace lsf::nn
