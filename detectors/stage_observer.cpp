// StageTap lookup and the StageTimer (see stage_observer.h).
#include "detectors/stage_observer.h"

#include "lib/core/check.h"
#include "lib/core/clock.h"

namespace lsf::det {

const Tensor* StageTap::find(const std::string& name) const {
    for (const auto& [n, t] : tensors)
        if (name == n) return t;
    return nullptr;
}

void StageTimer::on_stage_begin(const char*) { open_.push_back(now_s()); }

void StageTimer::on_stage_end(const char* stage, const StageTap&) {
    LSF_CHECK(!open_.empty(), "StageTimer: stage '%s' ended without a begin", stage);
    const double dt = now_s() - open_.back();
    open_.pop_back();
    for (auto& [name, s] : stages_)
        if (name == stage) {
            s += dt;
            return;
        }
    stages_.push_back({stage, dt});
}

double StageTimer::total() const {
    double t = 0;
    for (const auto& [name, s] : stages_) t += s;
    return t;
}

}  // namespace lsf::det
