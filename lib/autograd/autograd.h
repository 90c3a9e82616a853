// Reverse-mode autograd (docs/DEVELOPING.md, tinygrad's "record only if needed", micrograd's "+=").
// An op records a Node on its output only when grad mode is on and an input requires grad, so
// inference (the default for the embedded user) builds no graph and allocates nothing for it.
// Backward walks the nodes reachable from a scalar in reverse topological order, checks that every
// gradient has its input's shape and dtype, and accumulates into leaves' .grad() with "+=".
// Backward closures run with grad mode off and capture detached inputs (no reference cycles).
#pragma once
#include <functional>
#include <initializer_list>
#include <memory>
#include <string>
#include <vector>

#include "lib/core/tensor.h"

namespace lsf {

using Grads = std::vector<Tensor>;  // one entry per recorded input; undefined = no gradient
using BackwardFn = std::function<Grads(const Tensor& grad_out)>;

struct Node {
    const char* name = "";                              // op name, as in lib/ops/ops.def
    std::vector<std::shared_ptr<TensorImpl>> inputs;    // nullptr where the input needs no grad
    BackwardFn backward;
};

// Grad mode is thread-local and on by default; leaves still need set_requires_grad(true).
bool grad_enabled();
class NoGradGuard {
public:
    NoGradGuard();
    ~NoGradGuard();
    NoGradGuard(const NoGradGuard&) = delete;
    NoGradGuard& operator=(const NoGradGuard&) = delete;
private:
    bool prev_;
};

// True when an op over these inputs must record (grad mode on and some input requires grad).
bool needs_grad(std::initializer_list<const Tensor*> inputs);
inline bool needs_grad(const Tensor& a) { return needs_grad({&a}); }
inline bool needs_grad(const Tensor& a, const Tensor& b) { return needs_grad({&a, &b}); }
inline bool needs_grad(const Tensor& a, const Tensor& b, const Tensor& c) { return needs_grad({&a, &b, &c}); }

// Attach the op's node to `out` (which becomes a non-leaf requiring grad).
void record(Tensor& out, const char* name, const std::vector<Tensor>& inputs, BackwardFn backward);

// Per-op time of backward passes: while a BackwardProfile lives on a thread, every backward() on
// that thread adds each node's backward call (wall time, its name from ops.def) to it. Used by
// `lsf bench detector` to show where a training step's backward goes.
struct OpTime {
    std::string name;
    int64_t calls = 0;
    double seconds = 0;
};
class BackwardProfile {
public:
    BackwardProfile();
    ~BackwardProfile();
    BackwardProfile(const BackwardProfile&) = delete;
    BackwardProfile& operator=(const BackwardProfile&) = delete;
    void add(const char* name, double seconds);
    std::vector<OpTime> by_time() const;  // descending total time
private:
    BackwardProfile* prev_;
    std::vector<OpTime> ops_;
};

// Run backward from `root` (one element) with d root = 1, or from any root with a given gradient.
void backward(const Tensor& root);
void backward(const Tensor& root, const Tensor& grad_root);

}  // namespace lsf
