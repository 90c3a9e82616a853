// AnchorHeadSingle::loss (anchor_head_template.py get_cls_layer_loss + get_box_reg_layer_loss;
// docs/detectors.md). Only positive anchors carry loc/dir weight, so those terms are computed on
// the gathered positive rows (the other rows contribute exactly 0). Composite: no backward code.
#include <cmath>

#include "detectors/dense_heads/anchor_head_single.h"
#include "detectors/model_utils/angle_ops.h"
#include "lib/geometry/anchors.h"
#include "lib/ops/ops.h"

namespace lsf::det {
namespace {

Tensor constant(const std::vector<float>& v, const Shape& shape, DType dtype) {
    Tensor t = Tensor::from_vector<float>(v, shape);
    return dtype == DType::f32 ? t : t.to(dtype);
}

}  // namespace

RpnLoss AnchorHeadSingle::loss(const DenseHeadOutput& out, const std::vector<AnchorTargets>& targets) const {
    const int64_t B = out.cls_preds.size(0), N = anchors_.count(), C = num_class_;
    check_shape(out.cls_preds, {B, N, C}, "AnchorHeadSingle cls_preds");
    check_shape(out.box_preds, {B, N, 7}, "AnchorHeadSingle box_preds");
    LSF_CHECK(int64_t(targets.size()) == B, "AnchorHeadSingle loss: %zu targets for batch %lld", targets.size(),
              (long long)B);
    const DType dt = out.cls_preds.dtype();
    const bool with_dir = out.dir_cls_preds.defined();
    const int bins = cfg_.num_dir_bins;
    std::vector<float> one_hot(size_t(B * N * C), 0.f), cls_w(size_t(B * N), 0.f), pos_w, pos_tgt;
    std::vector<int64_t> pos_rows, dir_tgt;
    for (int64_t b = 0; b < B; ++b) {
        const AnchorTargets& t = targets[size_t(b)];
        LSF_CHECK(int64_t(t.labels.size()) == N && int64_t(t.reg_targets.size()) == N * 7,
                  "AnchorHeadSingle loss: targets of frame %lld do not match %lld anchors", (long long)b, (long long)N);
        const float norm = 1.f / float(std::max<int64_t>(1, t.num_positives()));
        for (int64_t n = 0; n < N; ++n) {
            const int32_t l = t.labels[size_t(n)];
            if (l < 0) continue;  // ignored: weight 0
            cls_w[size_t(b * N + n)] = norm;
            if (l == 0) continue;
            one_hot[size_t((b * N + n) * C + (C == 1 ? 0 : l - 1))] = 1.f;
            pos_rows.push_back(b * N + n);
            pos_w.push_back(norm);
            const float* r = t.reg_targets.data() + n * 7;
            pos_tgt.insert(pos_tgt.end(), r, r + 7);
            dir_tgt.push_back(direction_bin_target(double(r[6]) + anchors_.anchor(n)[6], cfg_.dir_offset, bins));
        }
    }
    const RpnLossWeights& lw = cfg_.loss_config.loss_weights;
    RpnLoss loss;
    Tensor logits = reshape(out.cls_preds, {B * N, C});
    Tensor focal = sigmoid_focal_loss(logits, constant(one_hot, {B * N, C}, dt), 0.25, 2.0);
    loss.cls = sum(focal * constant(cls_w, {B * N, 1}, dt)) * (lw.cls_weight / double(B));

    const int64_t P = int64_t(pos_rows.size());
    if (P == 0) {
        loss.loc = Tensor::zeros({}, dt);
        loss.dir = Tensor::zeros({}, dt);
        loss.total = loss.cls;
        return loss;
    }
    const Tensor idx = Tensor::from_vector<int64_t>(pos_rows, {P});
    const Tensor w = constant(pos_w, {P, 1}, dt);
    Tensor box = index_select(reshape(out.box_preds, {B * N, 7}), 0, idx);  // (P, 7)
    Tensor tgt = constant(pos_tgt, {P, 7}, dt);
    std::vector<float> cw6(lw.code_weights.begin(), lw.code_weights.begin() + 6);
    Tensor cw = constant(cw6, {1, 6}, dt);
    Tensor loc_xyz = smooth_l1(slice(box, 1, 0, 6) * cw, slice(tgt, 1, 0, 6) * cw, 1.0 / 9.0);  // (P, 6)
    // add_sin_difference: sin(p)cos(t) - cos(p)sin(t) = sin(p - t)
    Tensor d_head = sin_difference(slice(box, 1, 6, 7), slice(tgt, 1, 6, 7)) * lw.code_weights[6];
    Tensor loc_head = smooth_l1(d_head, Tensor::zeros({P, 1}, dt), 1.0 / 9.0);  // (P, 1)
    loss.loc = (sum(loc_xyz * w) + sum(loc_head * w)) * (lw.loc_weight / double(B));
    if (with_dir) {
        check_shape(out.dir_cls_preds, {B, N, bins}, "AnchorHeadSingle dir_cls_preds");
        Tensor dl = index_select(reshape(out.dir_cls_preds, {B * N, bins}), 0, idx);  // (P, bins)
        Tensor ce = cross_entropy(dl, Tensor::from_vector<int64_t>(dir_tgt, {P}));      // (P)
        loss.dir = sum(ce * reshape(w, {P})) * (lw.dir_weight / double(B));
    } else {
        loss.dir = Tensor::zeros({}, dt);
    }
    loss.total = loss.cls + loss.loc + loss.dir;
    return loss;
}

}  // namespace lsf::det
