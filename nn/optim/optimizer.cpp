// Optimizer state plumbing, SGD, Adam/AdamW and gradient clipping (see optimizer.h).
#include "nn/optim/optimizer.h"

#include <cmath>
#include <cstring>
#include <map>

#include "nn/optim/optim_kernels.h"
#include "nn/state_dict.h"

namespace lsf::nn {

std::vector<NamedTensor> Optimizer::state() const {
    std::vector<NamedTensor> out;
    step_tensor_.data<int64_t>()[0] = step_;
    out.push_back({"step", step_tensor_});
    for (const auto& [prefix, arena] : state_arenas())
        for (const ParamSlot& s : store_.slots()) out.push_back({prefix + "/" + s.name, store_.view(arena, s)});
    return out;
}

void Optimizer::load_state(const std::vector<NamedTensor>& given, const std::string& what) {
    std::vector<NamedTensor> mine = state();
    std::vector<std::string> problems = state_mismatches(given, mine, "optimizer");
    LSF_CHECK(problems.empty(), "%s: optimizer state does not match the optimizer: %s", what.c_str(),
              join_problems(problems).c_str());
    std::map<std::string, const Tensor*> by_name;
    for (const NamedTensor& g : given) by_name[g.name] = &g.tensor;
    for (NamedTensor& m : mine) m.tensor.copy_from(*by_name[m.name]);
    step_ = step_tensor_.data<int64_t>()[0];
}

// ---------------- SGD ----------------

SGD::SGD(ParamStore& store, double lr, double momentum, double wd, bool nesterov_)
    : Optimizer(store, lr), weight_decay(wd), nesterov(nesterov_), momentum_(momentum), buf_(store.new_arena()) {
    LSF_CHECK(lr >= 0 && momentum >= 0 && wd >= 0, "SGD: invalid lr %g / momentum %g / weight_decay %g", lr, momentum,
              wd);
    LSF_CHECK(!nesterov || momentum > 0, "SGD: nesterov needs momentum > 0");
}

void SGD::step() {
    store_.check_attached();
    const bool first = step_ == 0;
    for (const ParamSlot& s : store_.slots()) {
        if (!s.param.requires_grad()) continue;
        kernels::sgd_step(store_.data() + s.offset, store_.grad() + s.offset, buf_.data<float>() + s.offset, s.numel,
                          float(lr_), float(momentum_), float(weight_decay), nesterov, first);
    }
    ++step_;
}

std::vector<std::pair<std::string, Tensor>> SGD::state_arenas() const { return {{"momentum_buffer", buf_}}; }

// ---------------- Adam / AdamW ----------------

Adam::Adam(ParamStore& store, double lr, double b1, double b2, double eps_, double wd, bool decoupled_)
    : Optimizer(store, lr),
      beta1(b1),
      beta2(b2),
      eps(eps_),
      weight_decay(wd),
      decoupled(decoupled_),
      exp_avg_(store.new_arena()),
      exp_avg_sq_(store.new_arena()) {
    LSF_CHECK(lr >= 0 && b1 >= 0 && b1 < 1 && b2 >= 0 && b2 < 1 && eps >= 0 && wd >= 0,
              "Adam: invalid lr %g / betas (%g, %g) / eps %g / weight_decay %g", lr, b1, b2, eps, wd);
}

void Adam::step() {
    store_.check_attached();
    ++step_;
    // Bias corrections use the current beta1 (OneCycle changes it every step), as torch does.
    const double bc1 = 1.0 - std::pow(beta1, double(step_));
    const double bc2 = 1.0 - std::pow(beta2, double(step_));
    kernels::AdamScalars k;
    k.beta1 = float(beta1);
    k.beta2 = float(beta2);
    k.eps = float(eps);
    k.l2 = decoupled ? 0.0f : float(weight_decay);
    k.decay = decoupled ? float(1.0 - lr_ * weight_decay) : 1.0f;
    k.step_size = float(lr_ / bc1);
    k.bc2_sqrt = float(std::sqrt(bc2));
    for (const ParamSlot& s : store_.slots()) {
        if (!s.param.requires_grad()) continue;
        kernels::adam_step(store_.data() + s.offset, store_.grad() + s.offset, exp_avg_.data<float>() + s.offset,
                           exp_avg_sq_.data<float>() + s.offset, s.numel, k);
    }
}

std::vector<std::pair<std::string, Tensor>> Adam::state_arenas() const {
    return {{"exp_avg", exp_avg_}, {"exp_avg_sq", exp_avg_sq_}};
}

// ---------------- gradient clipping ----------------

double grad_norm(const ParamStore& store) {
    store.check_attached();
    return std::sqrt(kernels::sum_squares(store.grad(), store.arena_size()));  // padding is zero
}

double clip_grad_norm(ParamStore& store, double max_norm) {
    LSF_CHECK(max_norm > 0, "clip_grad_norm: max_norm must be positive, got %g", max_norm);
    const double total = grad_norm(store);
    const double coef = max_norm / (total + 1e-6);
    if (coef < 1.0) kernels::scale(store.grad(), store.arena_size(), float(coef));
    return total;
}

}  // namespace lsf::nn
