// Divergence detection for the training loop (train_utils.h): a NaN / Inf or exploding loss, a
// NaN / Inf weight or BatchNorm buffer after a step, or a forward pass that meets degenerate
// proposals all stop training with one error, DivergedError, whose message starts with
// "training stopped:" and says what diverged and at which epoch / iteration (`lsf train` exits 3).
// OpenPCDet has no such stop (a diverged run ends in "ERROR: FG=0, BG=0" in its ProposalTargetLayer
// or trains on with NaN weights); this one fires before anything non-finite reaches a checkpoint.
#pragma once
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "lib/core/check.h"
#include "nn/module.h"

namespace lsf::det {

// Thrown by the training loop when the run diverged, and by model code (ProposalTargetLayer) when
// a training forward pass meets values only a diverged model produces; the loop rethrows the
// latter with the epoch and iteration.
class DivergedError : public Error {
public:
    using Error::Error;
};

class DivergenceMonitor {
public:
    // explode_factor: a finite loss more than this many times the run's first loss is divergence.
    explicit DivergenceMonitor(double explode_factor = 1000.0) : factor_(explode_factor) {}

    // Before the step: the loss (and its terms, to name the largest) must be finite and below
    // factor x the first loss seen by this monitor.
    void check_loss(double loss, const std::vector<std::pair<std::string, double>>& terms, int epoch, int64_t it,
                    const std::string& last_ckpt);
    // After the step: every parameter and buffer (BatchNorm running statistics) must be finite.
    void check_state(const nn::Module& model, int epoch, int64_t it, const std::string& last_ckpt) const;
    // A DivergedError from the forward pass, restated with the epoch and iteration.
    [[noreturn]] static void rethrow_forward(const DivergedError& e, int epoch, int64_t it,
                                             const std::string& last_ckpt);

private:
    double factor_;
    double first_loss_ = -1;  // the first finite loss this run computed
};

}  // namespace lsf::det
