// AnchorHeadSingle: construction, forward and box decoding (see anchor_head_single.h); the loss
// is in anchor_head_loss.cpp.
#include "detectors/dense_heads/anchor_head_single.h"

#include <algorithm>
#include <cmath>

#include "lib/geometry/anchors.h"
#include "lib/kernels/conv1x1_bf16_onednn.h"
#include "lib/kernels/conv2d_1x1_nhwc.h"
#include "lib/ops/dispatch.h"
#include "lib/ops/ops.h"
#include "nn/init.h"

namespace lsf::det {
namespace {

// t in f32: t itself when it already is (Tensor::to copies even then).
Tensor as_f32(const Tensor& t) { return t.dtype() == DType::f32 ? t : t.to(DType::f32); }

// The decoded heading box[6] turned by the direction bin the logits d (bins) pick: the first maximum.
void apply_dir_logits(const AnchorHeadConfig& cfg, const float* d, float* box) {
    const int bins = cfg.num_dir_bins;
    const int best = int(std::max_element(d, d + bins) - d);
    box[6] = float(apply_direction_bin(box[6], best, cfg.dir_offset, cfg.dir_limit_offset, bins));
}

}  // namespace

AnchorHeadSingle::AnchorHeadSingle(const AnchorHeadConfig& cfg, const std::vector<std::string>& class_names,
                                   int64_t input_channels, const sparse::GridInfo& grid, Rng& rng)
    : nn::Module("AnchorHeadSingle"),
      cfg_(cfg),
      num_class_(cfg.class_agnostic ? 1 : int(class_names.size())),
      input_channels_(input_channels),
      anchors_(build_anchor_set(cfg, class_names, grid)) {
    assigner_ = std::make_unique<AxisAlignedTargetAssigner>(cfg, anchors_);
    const int64_t A = anchors_.num_anchors_per_location;
    conv_cls_ = register_module("conv_cls", std::make_shared<nn::Conv2d>(input_channels, A * num_class_, 1, 1, 0, true, rng));
    conv_box_ = register_module("conv_box", std::make_shared<nn::Conv2d>(input_channels, A * 7, 1, 1, 0, true, rng));
    if (cfg.use_direction_classifier)
        conv_dir_cls_ = register_module(
            "conv_dir_cls", std::make_shared<nn::Conv2d>(input_channels, A * cfg.num_dir_bins, 1, 1, 0, true, rng));
    const double pi = 0.01;  // init_weights: prior probability of a positive
    nn::constant_(conv_cls_->bias, -std::log((1 - pi) / pi));
    nn::normal_(conv_box_->weight, 0.0, 0.001, rng);
}

DenseHeadOutput AnchorHeadSingle::forward(const Tensor& x) {
    LSF_CHECK(x.dim() == 4 && x.size(1) == input_channels_ && x.size(2) == anchors_.ny && x.size(3) == anchors_.nx,
              "AnchorHeadSingle: expected spatial_features_2d (B, %lld, %d, %d), got %s", (long long)input_channels_,
              anchors_.ny, anchors_.nx, x.str().c_str());
    const int64_t B = x.size(0), N = anchors_.count(), C = input_channels_, HW = x.size(2) * x.size(3);
    // The three 1x1 convs as one GEMM over their stacked weights, so the 512-channel map is read once
    // (forward) and the backward is two GEMMs: y (B, O, HW) = W (O, C) x (B, C, HW) + b, O = A (classes
    // + 7 + bins); then (B, HW, O) is anchor order and each head is a slice of it.
    std::vector<Tensor> ws{reshape(conv_cls_->weight, {-1, C}), reshape(conv_box_->weight, {-1, C})};
    std::vector<Tensor> bs{conv_cls_->bias, conv_box_->bias};
    if (conv_dir_cls_) ws.push_back(reshape(conv_dir_cls_->weight, {-1, C})), bs.push_back(conv_dir_cls_->bias);
    const Tensor w = concat(ws, 0), b = concat(bs, 0);  // (O, C), (O)
    const int64_t O = w.size(0);
    Tensor t;  // (B, HW, O)
    if (needs_grad(x, w, b)) {
        const Tensor w1 = reshape(w, {1, O, C});
        const Tensor y = matmul(B == 1 ? w1 : concat(std::vector<Tensor>(size_t(B), w1), 0), reshape(x, {B, C, HW}));
        t = permute(add(y, reshape(b, {O, 1})), {0, 2, 1});
    } else if (precision_ == nn::Precision::bf16 && x.dtype() == DType::f32) {  // inference in bf16, f32 out
        t = Tensor::empty({B, HW, O}, DType::f32);
        LSF_CHECK(kernels::conv2d_1x1_to_nhwc_bf16(x.data<float>(), w.data<float>(), b.data<float>(), B, C, HW, O,
                                                   t.data<float>()),
                  "AnchorHeadSingle: oneDNN has no bf16 matmul for (%lld, %lld) x (%lld, %lld)", (long long)(B * HW),
                  (long long)C, (long long)C, (long long)O);
    } else {  // no history to record: straight into anchor order, t = x^T W^T + b
        t = Tensor::empty({B, HW, O}, x.dtype());
        LSF_DISPATCH_FLOAT(x.dtype(), T, {
            kernels::conv2d_1x1_to_nhwc<T>(x.data<T>(), w.data<T>(), b.data<T>(), B, C, HW, O, t.data<T>());
        });
    }
    int64_t c0 = 0;
    auto take = [&](int64_t per_anchor) {  // the next A * per_anchor channels -> (B, N, per_anchor)
        const int64_t n = anchors_.num_anchors_per_location * per_anchor;
        Tensor part = reshape(slice(t, 2, c0, c0 + n), {B, N, per_anchor});
        c0 += n;
        return part;
    };
    DenseHeadOutput out;
    out.cls_preds = take(num_class_);
    out.box_preds = take(7);
    if (conv_dir_cls_) out.dir_cls_preds = take(cfg_.num_dir_bins);
    return out;
}

std::vector<AnchorTargets> AnchorHeadSingle::assign_targets(const std::vector<GtBoxes>& gt) const {
    std::vector<AnchorTargets> t;
    for (const GtBoxes& g : gt) t.push_back(assigner_->assign(g));
    return t;
}

PredictedBoxes AnchorHeadSingle::predict_boxes(const DenseHeadOutput& out) const {
    const int64_t B = out.cls_preds.size(0), N = anchors_.count();
    check_shape(out.box_preds, {B, N, 7}, "AnchorHeadSingle box_preds");
    PredictedBoxes p;
    p.batch = B;
    p.num_anchors = N;
    p.num_class = num_class_;
    p.cls_logits = as_f32(out.cls_preds).to_vector<float>();
    const Tensor codes = as_f32(out.box_preds);
    p.boxes.resize(size_t(B * N * 7));
    const Tensor dir = out.dir_cls_preds.defined() ? as_f32(out.dir_cls_preds) : Tensor();
    const ResidualCoder coder;
    for (int64_t b = 0; b < B; ++b) {
        float* boxes = p.boxes.data() + b * N * 7;
        coder.decode(codes.data<float>() + b * N * 7, anchors_.anchors.data(), int(N), boxes);
        if (!dir.defined()) continue;
        for (int64_t n = 0; n < N; ++n)
            apply_dir_logits(cfg_, dir.data<float>() + (b * N + n) * cfg_.num_dir_bins, boxes + n * 7);
    }
    return p;
}

PredictedBoxes AnchorHeadSingle::predict_boxes_above(const DenseHeadOutput& out, int64_t b, double min_prob) const {
    const int64_t B = out.cls_preds.size(0), N = anchors_.count(), C = num_class_;
    LSF_CHECK(b >= 0 && b < B, "predict_boxes_above: frame %lld of %lld", (long long)b, (long long)B);
    check_shape(out.box_preds, {B, N, 7}, "AnchorHeadSingle box_preds");
    const Tensor cls = as_f32(out.cls_preds), codes = as_f32(out.box_preds);
    const Tensor dir = out.dir_cls_preds.defined() ? as_f32(out.dir_cls_preds) : Tensor();
    const float* lg = cls.data<float>() + b * N * C;
    // prob >= min_prob <=> logit >= log(min_prob / (1 - min_prob)); the margin keeps every row whose
    // probability rounds onto the threshold (post-processing compares the probabilities exactly).
    const double lt = min_prob <= 0 ? -HUGE_VAL : min_prob >= 1 ? HUGE_VAL : std::log(min_prob / (1 - min_prob)) - 1e-4;
    PredictedBoxes p;
    p.batch = 1, p.num_class = C;
    for (int64_t n = 0; n < N; ++n) {
        float best = lg[n * C];
        for (int64_t c = 1; c < C; ++c) best = std::max(best, lg[n * C + c]);
        if (double(best) >= lt) p.anchor_index.push_back(n);
    }
    p.num_anchors = int64_t(p.anchor_index.size());
    p.cls_logits.resize(size_t(p.num_anchors * C));
    p.boxes.resize(size_t(p.num_anchors * 7));
    const ResidualCoder coder;
    for (int64_t r = 0; r < p.num_anchors; ++r) {
        const int64_t n = p.anchor_index[size_t(r)];
        std::copy(lg + n * C, lg + (n + 1) * C, p.cls_logits.data() + r * C);
        float* box = p.boxes.data() + r * 7;
        coder.decode(codes.data<float>() + (b * N + n) * 7, anchors_.anchors.data() + n * 7, 1, box);
        if (dir.defined()) apply_dir_logits(cfg_, dir.data<float>() + (b * N + n) * cfg_.num_dir_bins, box);
    }
    return p;
}

}  // namespace lsf::det
