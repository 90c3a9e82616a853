// Raw-pointer kernels of the optimizers (docs/DEVELOPING.md: pointers and sizes in, no tensors).
// Elementwise updates are parallel over elements (each written by one thread). The sum of squares
// is computed in fixed 4096-element blocks in double and the blocks are added in order, so the
// gradient norm, and hence clipping, does not depend on the thread count.
#pragma once
#include <cstdint>

namespace lsf::nn::kernels {

// torch.optim.SGD (dampening 0): g' = g + wd p; buf = first ? g' : momentum buf + g';
// p -= lr * (nesterov ? g' + momentum buf : buf). momentum = 0: p -= lr g'.
void sgd_step(float* p, const float* g, float* buf, int64_t n, float lr, float momentum, float weight_decay,
              bool nesterov, bool first);

struct AdamScalars {
    float beta1, beta2, eps;
    float l2;         // Adam's coupled weight decay: g' = g + l2 p   (0 for AdamW / OpenPCDet)
    float decay;      // decoupled weight decay factor: p *= decay    (1 - lr wd; 1 for Adam)
    float step_size;  // lr / (1 - beta1^t)
    float bc2_sqrt;   // sqrt(1 - beta2^t)
};
// torch.optim.Adam / AdamW single-tensor step: m = b1 m + (1 - b1) g'; v = b2 v + (1 - b2) g'^2;
// p -= step_size * m / (sqrt(v) / bc2_sqrt + eps).
void adam_step(float* p, const float* g, float* m, float* v, int64_t n, const AdamScalars& s);

double sum_squares(const float* x, int64_t n);  // deterministic, see above
void scale(float* x, int64_t n, float s);

}  // namespace lsf::nn::kernels
