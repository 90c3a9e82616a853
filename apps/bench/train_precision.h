// `lsf bench detector --train-precision bf16` (docs/performance.md, "bf16 training"): the training
// step (training-mode forward + loss, backward) in f32 and with OPTIMIZATION.PRECISION bf16 on the
// same frame and the same weights, interleaved A B A B repetition by repetition after two warm-ups of
// each, per part: the whole step, its forward and backward, the BEV backbone's forward (stage
// backbone_2d: the bf16 chains of the blocks and the f32 deblocks) and the backward of the blocks'
// chains (op conv_bn_relu_chain); median and range of each and of the per-repetition ratio f32 / bf16.
#pragma once
#include "apps/bench/bench_util.h"
#include "detectors/datasets/dataset.h"
#include "detectors/detector.h"

namespace lsf::bench {

// model's gradients are overwritten; its training precision is f32 again afterwards.
void train_precision_ab(det::Detector3D& model, const det::Batch& batch, int reps, Report* rep);

}  // namespace lsf::bench
