// Module: a named registry of parameters, buffers and child modules (torch.nn.Module's bookkeeping).
// Names join with '.' exactly like PyTorch's state_dict keys, so an OpenPCDet model's keys
// (`backbone_2d.blocks.0.1.weight`, `...running_mean`, `...num_batches_tracked`) come out of the
// same composition, and weight import/export is a name lookup. Registration order is state_dict
// order: a module's parameters, then its buffers, then each child in turn (pre-order).
// Layer is a Module with one-tensor forward (what Sequential chains); detectors derive from Module
// and give their forward typed structs (docs/DEVELOPING.md).
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "lib/core/tensor.h"

namespace lsf::nn {

struct NamedTensor {
    std::string name;
    Tensor tensor;
};

class Module {
public:
    explicit Module(std::string type_name) : type_name_(std::move(type_name)) {}
    virtual ~Module() = default;
    Module(const Module&) = delete;
    Module& operator=(const Module&) = delete;

    const std::string& type_name() const { return type_name_; }  // "Conv2d", "BaseBEVBackbone"

    // ---- what the module holds (names are local: "weight", "0", "blocks") ----
    // A parameter is a floating leaf that requires grad; a buffer is state saved with the model
    // but not optimised (running_mean, num_batches_tracked). Both are kept by handle, so in-place
    // updates (optimizer, batch_norm, checkpoint loading) are seen through every copy.
    Tensor register_parameter(const std::string& name, Tensor t);
    Tensor register_buffer(const std::string& name, Tensor t);
    template <class M> std::shared_ptr<M> register_module(const std::string& name, std::shared_ptr<M> m) {
        add_child(name, m);
        return m;
    }

    // ---- recursive views with full dotted names ----
    std::vector<NamedTensor> named_parameters(const std::string& prefix = "") const;
    std::vector<NamedTensor> named_buffers(const std::string& prefix = "") const;
    std::vector<NamedTensor> state_dict(const std::string& prefix = "") const;  // PyTorch order
    std::vector<std::pair<std::string, Module*>> named_modules(const std::string& prefix = "");
    const std::vector<std::pair<std::string, std::shared_ptr<Module>>>& children() const { return children_; }
    Module& child(const std::string& name) const;  // a direct child; error when absent

    // Parameter count (weights and BN affine terms; running statistics are buffers, not counted).
    int64_t num_parameters(bool trainable_only = false) const;

    // ---- modes ----
    void train(bool on = true);  // recursive, like torch: BatchNorm/Dropout read is_training()
    void eval() { train(false); }
    bool is_training() const { return training_; }
    void requires_grad_(bool on);  // freeze (false) or unfreeze every parameter below this module

    // Zero the accumulated gradients in place (keeps a ParamStore's grad views attached).
    void zero_grad();

    // One line per tensor: name, shape, count; and the total (a model summary for logs).
    std::string summary() const;

private:
    void add_child(const std::string& name, std::shared_ptr<Module> m);
    void check_new_name(const std::string& name) const;
    void collect(std::vector<NamedTensor>& out, const std::string& prefix, bool params, bool buffers) const;

    std::string type_name_;
    bool training_ = true;
    std::vector<std::pair<std::string, Tensor>> params_, buffers_;
    std::vector<std::pair<std::string, std::shared_ptr<Module>>> children_;
};

// A module with a single-tensor forward pass: what Sequential chains.
class Layer : public Module {
public:
    using Module::Module;
    virtual Tensor forward(const Tensor& x) = 0;
    Tensor operator()(const Tensor& x) { return forward(x); }
};

// torch.nn.Sequential: children named "0", "1", ... (indices count parameterless layers too, so
// `blocks.0.1.weight` is the Conv2d after a ZeroPad2d, as in OpenPCDet).
class Sequential : public Layer {
public:
    Sequential() : Layer("Sequential") {}
    explicit Sequential(std::vector<std::shared_ptr<Layer>> layers);
    Sequential& add(std::shared_ptr<Layer> layer);
    Tensor forward(const Tensor& x) override;
    size_t size() const { return layers_.size(); }
    Layer& operator[](size_t i) const;

private:
    std::vector<std::shared_ptr<Layer>> layers_;
};

// torch.nn.ModuleList: an indexed container with no forward (OpenPCDet's `blocks`, `deblocks`).
template <class M = Module> class ModuleList : public Module {
public:
    ModuleList() : Module("ModuleList") {}
    ModuleList& add(std::shared_ptr<M> m) {
        register_module(std::to_string(items_.size()), m);
        items_.push_back(std::move(m));
        return *this;
    }
    size_t size() const { return items_.size(); }
    M& operator[](size_t i) const {
        LSF_CHECK(i < items_.size(), "ModuleList index %zu out of range (size %zu)", i, items_.size());
        return *items_[i];
    }

private:
    std::vector<std::shared_ptr<M>> items_;
};

}  // namespace lsf::nn
