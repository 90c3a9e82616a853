// OneCycle learning-rate and momentum schedule of OpenPCDet's adam_onecycle
// (tools/train_utils/optimization/learning_schedules_fastai.py: OneCycle / LRSchedulerStep).
// With T = total steps and s1 = int(PCT_START * T):
//   steps [0, s1):  lr  = anneal_cos(LR / DIV_FACTOR, LR, step / s1),  mom = anneal_cos(MOMS[0], MOMS[1], .)
//   steps [s1, T):  lr  = anneal_cos(LR, LR / DIV_FACTOR / 1e4, (step - s1) / (T - s1)),
//                   mom = anneal_cos(MOMS[1], MOMS[0], .)
//   anneal_cos(a, b, pct) = b + (a - b) / 2 * (1 + cos(pi pct)).
// OpenPCDet calls step(accumulated_iter) before each iteration's forward; mom is Adam's beta1.
// The schedule is a pure function of the step, so a checkpoint only needs the step (`it`).
#pragma once
#include <cstdint>

#include "nn/optim/optimizer.h"

namespace lsf::nn {

double annealing_cos(double start, double end, double pct);

class OneCycle {
public:
    OneCycle(int64_t total_steps, double lr_max, double mom_start = 0.95, double mom_end = 0.85,
             double div_factor = 10.0, double pct_start = 0.4);
    double lr(int64_t step) const;
    double momentum(int64_t step) const;
    void step(int64_t step, Optimizer& opt) const;  // opt.set_lr(lr(step)); opt.set_momentum(momentum(step))
    int64_t total_steps() const { return total_; }
    int64_t phase_boundary() const { return s1_; }  // int(pct_start * total_steps)

private:
    int64_t total_, s1_;
    double lr_max_, mom_start_, mom_end_, div_factor_;
};

}  // namespace lsf::nn
