// The LSF teacher (LSF paper Sec. IV-A; docs/method.md): frozen by default (loaded from a checkpoint,
// eval mode, no gradient, never updated), or an exponential moving average of the student
// (3DOD-LSF update_ema_model): theta_T <- m theta_T + (1 - m) theta_S over the parameters only,
// BatchNorm running statistics and other buffers untouched.
#pragma once
#include "nn/module.h"

namespace lsf::det {

enum class TeacherMode { Frozen, Ema };

// requires_grad off for every parameter, eval mode: the teacher builds no graph and gets no
// gradient, and its BatchNorm layers use (and never update) their running statistics.
void freeze_teacher(nn::Module& teacher);

// theta_T <- m theta_T + (1 - m) theta_S for every parameter, matched by name (the two models
// must have the same parameter names, shapes and dtypes; checked). In place, no autograd history;
// f32 parameters are blended in double and rounded once.
void ema_update(nn::Module& teacher, const nn::Module& student, double momentum);

// One iteration's teacher update: nothing when frozen, ema_update when Ema.
void update_teacher(TeacherMode mode, nn::Module& teacher, const nn::Module& student, double momentum);

}  // namespace lsf::det
