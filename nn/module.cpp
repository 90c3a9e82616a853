// Module registry, recursion over children, modes and the summary (see module.h).
#include "nn/module.h"

#include <cstring>

namespace lsf::nn {

void Module::check_new_name(const std::string& name) const {
    LSF_CHECK(!name.empty() && name.find('.') == std::string::npos, "%s: invalid member name '%s' (non-empty, no '.')",
              type_name_.c_str(), name.c_str());
    for (const auto& p : params_)
        LSF_CHECK(p.first != name, "%s: '%s' registered twice", type_name_.c_str(), name.c_str());
    for (const auto& b : buffers_)
        LSF_CHECK(b.first != name, "%s: '%s' registered twice", type_name_.c_str(), name.c_str());
    for (const auto& c : children_)
        LSF_CHECK(c.first != name, "%s: '%s' registered twice", type_name_.c_str(), name.c_str());
}

Tensor Module::register_parameter(const std::string& name, Tensor t) {
    check_new_name(name);
    LSF_CHECK(t.defined() && t.is_leaf(), "%s: parameter '%s' must be a defined leaf tensor", type_name_.c_str(),
              name.c_str());
    t.set_requires_grad(true);  // checks the dtype is floating
    params_.push_back({name, t});
    return t;
}

Tensor Module::register_buffer(const std::string& name, Tensor t) {
    check_new_name(name);
    LSF_CHECK(t.defined(), "%s: buffer '%s' is undefined", type_name_.c_str(), name.c_str());
    buffers_.push_back({name, t});
    return t;
}

void Module::add_child(const std::string& name, std::shared_ptr<Module> m) {
    check_new_name(name);
    LSF_CHECK(m != nullptr, "%s: child '%s' is null", type_name_.c_str(), name.c_str());
    children_.push_back({name, std::move(m)});
}

Module& Module::child(const std::string& name) const {
    for (const auto& c : children_)
        if (c.first == name) return *c.second;
    LSF_FAIL("%s has no child module '%s'", type_name_.c_str(), name.c_str());
}

void Module::collect(std::vector<NamedTensor>& out, const std::string& prefix, bool params, bool buffers) const {
    if (params)
        for (const auto& p : params_) out.push_back({prefix + p.first, p.second});
    if (buffers)
        for (const auto& b : buffers_) out.push_back({prefix + b.first, b.second});
    for (const auto& c : children_) c.second->collect(out, prefix + c.first + ".", params, buffers);
}

static std::string dotted(const std::string& prefix) { return prefix.empty() ? "" : prefix + "."; }

std::vector<NamedTensor> Module::named_parameters(const std::string& prefix) const {
    std::vector<NamedTensor> out;
    collect(out, dotted(prefix), true, false);
    return out;
}

std::vector<NamedTensor> Module::named_buffers(const std::string& prefix) const {
    std::vector<NamedTensor> out;
    collect(out, dotted(prefix), false, true);
    return out;
}

std::vector<NamedTensor> Module::state_dict(const std::string& prefix) const {
    std::vector<NamedTensor> out;
    collect(out, dotted(prefix), true, true);
    return out;
}

std::vector<std::pair<std::string, Module*>> Module::named_modules(const std::string& prefix) {
    std::vector<std::pair<std::string, Module*>> out{{prefix, this}};
    for (const auto& c : children_) {
        auto sub = c.second->named_modules(prefix.empty() ? c.first : prefix + "." + c.first);
        out.insert(out.end(), sub.begin(), sub.end());
    }
    return out;
}

int64_t Module::num_parameters(bool trainable_only) const {
    int64_t n = 0;
    for (const NamedTensor& p : named_parameters())
        if (!trainable_only || p.tensor.requires_grad()) n += p.tensor.numel();
    return n;
}

void Module::train(bool on) {
    training_ = on;
    for (auto& c : children_) c.second->train(on);
}

void Module::requires_grad_(bool on) {
    for (auto& p : params_) p.second.impl().requires_grad = on;
    for (auto& c : children_) c.second->requires_grad_(on);
}

void Module::zero_grad() {
    for (const NamedTensor& p : named_parameters()) {
        Tensor g = p.tensor.grad();
        if (g.defined()) std::memset(g.raw(), 0, g.nbytes());
    }
}

std::string Module::summary() const {
    std::string s;
    for (const NamedTensor& p : named_parameters())
        s += strprintf("  %-52s %-20s %10lld\n", p.name.c_str(), p.tensor.str().c_str(), (long long)p.tensor.numel());
    for (const NamedTensor& b : named_buffers())
        s += strprintf("  %-52s %-20s (buffer)\n", b.name.c_str(), b.tensor.str().c_str());
    s += strprintf("  %s: %lld parameters (%lld trainable)\n", type_name_.c_str(), (long long)num_parameters(),
                   (long long)num_parameters(true));
    return s;
}

// ---------------- Sequential ----------------

Sequential::Sequential(std::vector<std::shared_ptr<Layer>> layers) : Layer("Sequential") {
    for (auto& l : layers) add(std::move(l));
}

Sequential& Sequential::add(std::shared_ptr<Layer> layer) {
    register_module(std::to_string(layers_.size()), layer);
    layers_.push_back(std::move(layer));
    return *this;
}

Tensor Sequential::forward(const Tensor& x) {
    Tensor h = x;
    for (auto& l : layers_) h = l->forward(h);
    return h;
}

Layer& Sequential::operator[](size_t i) const {
    LSF_CHECK(i < layers_.size(), "Sequential index %zu out of range (size %zu)", i, layers_.size());
    return *layers_[i];
}

}  // namespace lsf::nn
