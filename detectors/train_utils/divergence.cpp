// DivergenceMonitor: see divergence.h.
#include "detectors/train_utils/divergence.h"

#include <cmath>

#include "nn/checkpoint.h"

namespace lsf::det {
namespace {

std::string where(int epoch, int64_t it, const std::string& last_ckpt) {
    return strprintf(" at epoch %d iteration %lld (diverged: lower OPTIMIZATION.LR or check the data); the last "
                     "good checkpoint is %s", epoch + 1, (long long)it,
                     last_ckpt.empty() ? "(none)" : last_ckpt.c_str());
}

std::string num(double v) { return std::isnan(v) ? "NaN" : std::isinf(v) ? (v > 0 ? "Inf" : "-Inf") : strprintf("%g", v); }

}  // namespace

void DivergenceMonitor::check_loss(double loss, const std::vector<std::pair<std::string, double>>& terms, int epoch,
                                   int64_t it, const std::string& last_ckpt) {
    // The term that is non-finite, else the largest: what diverged.
    std::string term;
    double worst = -1;
    for (const auto& [name, v] : terms) {
        const double score = std::isfinite(v) ? std::fabs(v) : HUGE_VAL;
        if (score > worst) worst = score, term = name + " " + num(v);
    }
    const std::string part = term.empty() ? "" : " (" + term + ")";
    if (!std::isfinite(loss))
        throw DivergedError("training stopped: the loss is " + num(loss) + part + where(epoch, it, last_ckpt));
    if (first_loss_ < 0) {
        first_loss_ = loss;
        return;
    }
    if (first_loss_ > 0 && loss > factor_ * first_loss_)
        throw DivergedError("training stopped: the loss is " + num(loss) + part + strprintf(
                                ", more than %gx the run's first loss %g", factor_, first_loss_) +
                            where(epoch, it, last_ckpt));
}

void DivergenceMonitor::check_state(const nn::Module& model, int epoch, int64_t it, const std::string& last_ckpt) const {
    const nn::NonFiniteReport r = nn::find_non_finite(model.state_dict());
    if (!r.any()) return;
    throw DivergedError("training stopped: after the step the model's " + r.str() + where(epoch, it, last_ckpt));
}

void DivergenceMonitor::rethrow_forward(const DivergedError& e, int epoch, int64_t it, const std::string& last_ckpt) {
    std::string m = e.what();
    if (size_t b = m.rfind(" ["); b != std::string::npos && m.back() == ']') m.resize(b);  // LSF_CHECK's source tag
    throw DivergedError("training stopped: the forward pass met " + m + where(epoch, it, last_ckpt));
}

}  // namespace lsf::det
