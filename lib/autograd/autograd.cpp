// Graph recording and the reverse walk (see autograd.h).
#include "lib/autograd/autograd.h"

#include <algorithm>
#include <chrono>
#include <unordered_map>
#include <unordered_set>

#include "lib/kernels/elementwise.h"

namespace lsf {
namespace {
thread_local bool g_grad_enabled = true;
thread_local BackwardProfile* g_profile = nullptr;

// a + b into out (which may be a) for tensors of one shape and floating dtype: the elementwise sum
// of add / add_ without broadcasting, so that autograd needs nothing from lib/ops.
void sum_into(const Tensor& a, const Tensor& b, Tensor& out, const char* what) {
    LSF_CHECK(a.dtype() == b.dtype() && a.shape() == b.shape(), "%s: gradient %s does not match %s", what,
              b.str().c_str(), a.str().c_str());
    if (a.dtype() == DType::f64)
        kernels::binary_map(a.data<double>(), b.data<double>(), out.data<double>(), a.numel(),
                            [](double x, double y) { return x + y; });
    else {
        LSF_CHECK(a.dtype() == DType::f32, "%s: expected an f32 or f64 gradient, got %s", what, a.str().c_str());
        kernels::binary_map(a.data<float>(), b.data<float>(), out.data<float>(), a.numel(),
                            [](float x, float y) { return x + y; });
    }
}
}

BackwardProfile::BackwardProfile() : prev_(g_profile) { g_profile = this; }
BackwardProfile::~BackwardProfile() { g_profile = prev_; }

void BackwardProfile::add(Op op, double seconds) {
    for (OpTime& o : ops_)
        if (o.op == op) {
            ++o.calls, o.seconds += seconds;
            return;
        }
    ops_.push_back({op, op_name(op), 1, seconds});
}

OpTime BackwardProfile::of(Op op) const {
    for (const OpTime& o : ops_)
        if (o.op == op) return o;
    return {op, op_name(op), 0, 0};
}

std::vector<OpTime> BackwardProfile::by_time() const {
    std::vector<OpTime> v = ops_;
    std::stable_sort(v.begin(), v.end(), [](const OpTime& a, const OpTime& b) { return a.seconds > b.seconds; });
    return v;
}

bool grad_enabled() { return g_grad_enabled; }
NoGradGuard::NoGradGuard() : prev_(g_grad_enabled) { g_grad_enabled = false; }
NoGradGuard::~NoGradGuard() { g_grad_enabled = prev_; }

bool needs_grad(std::initializer_list<const Tensor*> inputs) {
    if (!g_grad_enabled) return false;
    for (const Tensor* t : inputs)
        if (t && t->defined() && t->requires_grad()) return true;
    return false;
}

void record(Tensor& out, Op op, const std::vector<Tensor>& inputs, BackwardFn backward) {
    auto node = std::make_shared<Node>();
    node->op = op;
    node->backward = std::move(backward);
    node->inputs.reserve(inputs.size());
    for (const Tensor& t : inputs)
        node->inputs.push_back(t.defined() && t.requires_grad() ? t.impl_ptr() : nullptr);
    out.impl().grad_fn = std::move(node);
    out.impl().requires_grad = true;
}

void backward(const Tensor& root) {
    LSF_CHECK(root.numel() == 1, "backward() needs a one-element tensor, got %s (pass a gradient instead)",
              root.str().c_str());
    backward(root, Tensor::ones(root.shape(), root.dtype()));
}

void backward(const Tensor& root, const Tensor& grad_root) {
    LSF_CHECK(root.requires_grad(), "backward(): the tensor does not require grad (no recorded history)");
    check_same_shape(root, grad_root, "backward() gradient");
    // Reverse topological order by iterative post-order DFS over grad_fn edges.
    std::vector<Node*> order;
    std::unordered_set<Node*> seen;
    std::vector<std::pair<Node*, size_t>> stack;
    if (Node* r = root.impl().grad_fn.get()) {
        stack.push_back({r, 0});
        seen.insert(r);
    }
    while (!stack.empty()) {
        auto& [n, i] = stack.back();
        if (i < n->inputs.size()) {
            TensorImpl* in = n->inputs[i++].get();
            Node* m = in ? in->grad_fn.get() : nullptr;
            if (m && seen.insert(m).second) stack.push_back({m, 0});
        } else {
            order.push_back(n);
            stack.pop_back();
        }
    }
    // A leaf owns its .grad (nn may point it into a gradient arena): the first gradient is copied,
    // later ones are added in place. An intermediate node's gradient is transient: the first one is
    // shared (no copy of an activation-sized tensor), later ones are summed out of place, because a
    // shared gradient may also be held by another slot (add's backward returns g twice).
    auto accumulate_leaf = [](std::shared_ptr<TensorImpl>& slot, const Tensor& g) {
        if (!slot) slot = g.clone().impl_ptr();
        else {
            Tensor acc(slot);
            sum_into(acc, g, acc, "backward");
        }
    };
    auto accumulate_node = [](std::shared_ptr<TensorImpl>& slot, const Tensor& g) {
        if (!slot) {
            slot = g.impl_ptr();
            return;
        }
        const Tensor prev(slot);
        Tensor s = Tensor::empty(prev.shape(), prev.dtype());
        sum_into(prev, g, s, "backward");
        slot = s.impl_ptr();
    };
    NoGradGuard no_grad;
    std::unordered_map<Node*, std::shared_ptr<TensorImpl>> grads;  // gradient of each node's output
    if (root.is_leaf()) {
        accumulate_leaf(root.impl().grad, grad_root);
        return;
    }
    grads[root.impl().grad_fn.get()] = grad_root.impl_ptr();
    for (auto it = order.rbegin(); it != order.rend(); ++it) {
        Node* n = *it;
        auto git = grads.find(n);
        if (git == grads.end()) continue;  // no gradient reached this node
        Tensor g(git->second);
        grads.erase(git);
        const auto t0 = std::chrono::steady_clock::now();
        Grads in_grads = n->backward(g);
        if (g_profile)
            g_profile->add(n->op, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        LSF_CHECK(in_grads.size() == n->inputs.size(), "op %s: backward returned %zu gradients for %zu inputs",
                  op_name(n->op), in_grads.size(), n->inputs.size());
        for (size_t i = 0; i < n->inputs.size(); ++i) {
            TensorImpl* in = n->inputs[i].get();
            if (!in || !in_grads[i].defined()) continue;
            const Tensor& gi = in_grads[i];
            LSF_CHECK(gi.shape() == in->shape && gi.dtype() == in->dtype,
                      "op %s: gradient %zu is %s but the input is %s(%s)", op_name(n->op), i, gi.str().c_str(),
                      dtype_name(in->dtype), shape_str(in->shape).c_str());
            if (in->grad_fn) accumulate_node(grads[in->grad_fn.get()], gi);
            else accumulate_leaf(in->grad, gi);
        }
    }
}

}  // namespace lsf
