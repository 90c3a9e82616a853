// OneCycle schedule (see onecycle.h), same phase arithmetic as OpenPCDet's LRSchedulerStep.
#include "nn/optim/onecycle.h"

#include <cmath>

namespace lsf::nn {

double annealing_cos(double start, double end, double pct) {
    const double cos_out = std::cos(M_PI * pct) + 1.0;
    return end + (start - end) / 2.0 * cos_out;
}

OneCycle::OneCycle(int64_t total, double lr_max, double mom_start, double mom_end, double div_factor, double pct_start)
    : total_(total),
      s1_(int64_t(pct_start * double(total))),
      lr_max_(lr_max),
      mom_start_(mom_start),
      mom_end_(mom_end),
      div_factor_(div_factor) {
    LSF_CHECK(pct_start > 0 && pct_start < 1, "OneCycle: PCT_START must be in (0, 1), got %g", pct_start);
    LSF_CHECK(s1_ > 0 && s1_ < total,
              "OneCycle: %lld iterations in total (epochs x iterations per epoch) are too few for PCT_START %g: "
              "its warm-up (int(%g * %lld) = %lld steps) or its decay would be empty; train more iterations",
              (long long)total, pct_start, pct_start, (long long)total, (long long)s1_);
    LSF_CHECK(lr_max > 0 && div_factor > 0, "OneCycle: invalid LR %g / DIV_FACTOR %g", lr_max, div_factor);
}

double OneCycle::lr(int64_t step) const {
    const double low = lr_max_ / div_factor_;
    if (step < s1_) return annealing_cos(low, lr_max_, double(step) / double(s1_));
    return annealing_cos(lr_max_, low / 1e4, double(step - s1_) / double(total_ - s1_));
}

double OneCycle::momentum(int64_t step) const {
    if (step < s1_) return annealing_cos(mom_start_, mom_end_, double(step) / double(s1_));
    return annealing_cos(mom_end_, mom_start_, double(step - s1_) / double(total_ - s1_));
}

void OneCycle::step(int64_t step, Optimizer& opt) const {
    LSF_CHECK(step >= 0, "OneCycle::step: negative step %lld", (long long)step);
    opt.set_lr(lr(step));
    opt.set_momentum(momentum(step));
}

}  // namespace lsf::nn
