// Optimizers over a ParamStore (torch.optim semantics, float32 arithmetic like PyTorch on CPU):
//   SGD    torch.optim.SGD(lr, momentum, weight_decay, nesterov)          OpenPCDet OPTIMIZER: sgd
//   Adam   torch.optim.Adam(lr, betas, eps, weight_decay = L2 in the grad)  OpenPCDet OPTIMIZER: adam
//   AdamW  decoupled weight decay p *= 1 - lr wd before the Adam step. This is exactly OpenPCDet's
//          adam_onecycle optimizer: OptimWrapper(Adam(betas = (0.9, 0.99)), true_wd = True,
//          bn_wd = True) decays every trainable parameter by (1 - wd lr) and then calls Adam with
//          weight_decay 0 (tools/train_utils/optimization/fastai_optim.py). The OneCycle schedule
//          (onecycle.h) sets lr and beta1 ("mom") before each step.
// Parameters with requires_grad = false are skipped (no decay either), as OpenPCDet does.
// State (momentum buffers, Adam moments) lives in arenas with the ParamStore's layout and is
// exposed per parameter for checkpoints: "exp_avg/<param name>", "step".
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "nn/module.h"
#include "nn/param_store.h"

namespace lsf::nn {

class Optimizer {
public:
    explicit Optimizer(ParamStore& store, double lr) : store_(store), lr_(lr) {}
    virtual ~Optimizer() = default;
    Optimizer(const Optimizer&) = delete;
    Optimizer& operator=(const Optimizer&) = delete;

    virtual void step() = 0;  // one update from the gradients in the store's grad arena
    void zero_grad() { store_.zero_grad(); }

    double lr() const { return lr_; }
    void set_lr(double lr) { lr_ = lr; }
    // The scheduler's "mom": SGD's momentum, Adam's beta1 (fastai OptimWrapper.mom).
    virtual double momentum() const = 0;
    virtual void set_momentum(double m) = 0;
    int64_t steps_taken() const { return step_; }

    // Checkpoint state: per-parameter tensors (views into the state arenas, same shape as the
    // parameter) and the scalar step count. load_state copies into them after checking names and
    // shapes; `what` names the source (a file) in errors.
    virtual std::vector<NamedTensor> state() const;
    void load_state(const std::vector<NamedTensor>& state, const std::string& what);
    ParamStore& store() const { return store_; }

protected:
    // (prefix, arena) pairs that make up this optimizer's per-parameter state.
    virtual std::vector<std::pair<std::string, Tensor>> state_arenas() const = 0;
    ParamStore& store_;
    double lr_;
    int64_t step_ = 0;
    mutable Tensor step_tensor_ = Tensor::zeros({}, DType::i64);  // mirrors step_ for state()/load_state()
};

class SGD : public Optimizer {
public:
    SGD(ParamStore& store, double lr, double momentum = 0.0, double weight_decay = 0.0, bool nesterov = false);
    void step() override;
    double momentum() const override { return momentum_; }
    void set_momentum(double m) override { momentum_ = m; }
    double weight_decay;
    bool nesterov;

private:
    std::vector<std::pair<std::string, Tensor>> state_arenas() const override;
    double momentum_;
    Tensor buf_;  // momentum buffers, arena layout
};

class Adam : public Optimizer {
public:
    // decoupled = false: torch.optim.Adam (L2 added to the gradient); true: AdamW.
    Adam(ParamStore& store, double lr, double beta1 = 0.9, double beta2 = 0.999, double eps = 1e-8,
         double weight_decay = 0.0, bool decoupled = false);
    void step() override;
    double momentum() const override { return beta1; }
    void set_momentum(double m) override { beta1 = m; }
    double beta1, beta2, eps, weight_decay;
    bool decoupled;

private:
    std::vector<std::pair<std::string, Tensor>> state_arenas() const override;
    Tensor exp_avg_, exp_avg_sq_;  // arena layout
};

class AdamW : public Adam {
public:
    AdamW(ParamStore& store, double lr, double beta1 = 0.9, double beta2 = 0.999, double eps = 1e-8,
          double weight_decay = 0.01)
        : Adam(store, lr, beta1, beta2, eps, weight_decay, true) {}
};

// torch.nn.utils.clip_grad_norm_ over the whole store: total = sqrt(sum g^2) over all gradients
// (frozen parameters have zero gradient and add nothing); when max_norm / (total + 1e-6) < 1 every
// gradient is multiplied by it. Returns the norm before clipping. Thread-count independent.
double clip_grad_norm(ParamStore& store, double max_norm);
double grad_norm(const ParamStore& store);

}  // namespace lsf::nn
