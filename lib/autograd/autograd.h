// Reverse-mode autograd (docs/DEVELOPING.md, tinygrad's "record only if needed", micrograd's "+=").
// Layering: lib/core (Tensor) <- lib/autograd (this) <- lib/ops; autograd needs from below only the
// tensor, the op table (lib/ops/op_table.h, generated from ops.def) and an elementwise kernel.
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
#include "lib/ops/op_table.h"

namespace lsf {

using Grads = std::vector<Tensor>;  // one entry per recorded input; undefined = no gradient
using BackwardFn = std::function<Grads(const Tensor& grad_out)>;

struct Node {
    Op op = Op::add;                                    // the recorded op (lib/ops/ops.def)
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
void record(Tensor& out, Op op, const std::vector<Tensor>& inputs, BackwardFn backward);

// Per-op time of backward passes: while a BackwardProfile lives on a thread, every backward() on
// that thread adds each node's backward call (wall time, by Op) to it. Used by
// `lsf bench detector` to show where a training step's backward goes.
struct OpTime {
    Op op;
    std::string name;  // op_name(op)
    int64_t calls = 0;
    double seconds = 0;
};
class BackwardProfile {
public:
    BackwardProfile();
    ~BackwardProfile();
    BackwardProfile(const BackwardProfile&) = delete;
    BackwardProfile& operator=(const BackwardProfile&) = delete;
    void add(Op op, double seconds);
    // The entry of `op` (calls 0 when none of its backwards ran under this profile).
    OpTime of(Op op) const;
    std::vector<OpTime> by_time() const;  // descending total time
private:
    BackwardProfile* prev_;
    std::vector<OpTime> ops_;
};

// Run backward from `root` (one element) with d root = 1, or from any root with a given gradient:
// `backward(loss)` (there is no Tensor::backward, so that lib/core does not depend on autograd).
void backward(const Tensor& root);
void backward(const Tensor& root, const Tensor& grad_root);

}  // namespace lsf
