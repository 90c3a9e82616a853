// PointHeadSimple: see point_head_simple.h.
#include "detectors/dense_heads/point_head_simple.h"

#include <algorithm>

#include "lib/geometry/transforms.h"
#include "lib/ops/ops.h"

namespace lsf::det {

PointHeadSimple::PointHeadSimple(const PointHeadConfig& cfg, int64_t num_class, int64_t input_channels, Rng& rng,
                                 DType dtype)
    : nn::Module("PointHeadSimple"), cfg_(cfg), num_class_(num_class), input_channels_(input_channels) {
    LSF_CHECK(num_class >= 1 && input_channels >= 1, "PointHeadSimple: num_class %lld, input channels %lld",
              (long long)num_class, (long long)input_channels);
    cls_layers_ = register_module("cls_layers", std::make_shared<nn::Sequential>());  // make_fc_layers
    int64_t c = input_channels;
    for (int w : cfg.cls_fc) {
        cls_layers_->add(std::make_shared<nn::Linear>(c, w, false, rng, dtype));
        cls_layers_->add(std::make_shared<nn::BatchNorm1d>(w, 1e-5, 0.1, dtype));
        cls_layers_->add(std::make_shared<nn::ReLU>());
        c = w;
    }
    cls_layers_->add(std::make_shared<nn::Linear>(c, num_class, true, rng, dtype));
}

PointHeadOutput PointHeadSimple::forward(const Tensor& features) {
    LSF_CHECK(features.dim() == 2 && features.size(1) == input_channels_,
              "PointHeadSimple: expected point features (N, %lld), got %s", (long long)input_channels_,
              features.str().c_str());
    PointHeadOutput o;
    o.point_cls_preds = cls_layers_->forward(features);
    o.point_cls_scores = max(sigmoid(o.point_cls_preds), 1);
    return o;
}

std::vector<int32_t> PointHeadSimple::assign_targets(const Tensor& point_coords, const std::vector<GtBoxes>& gt) const {
    LSF_CHECK(point_coords.dim() == 2 && point_coords.size(1) == 4 && point_coords.dtype() == DType::f32,
              "PointHeadSimple: expected point_coords (N, 4) f32, got %s", point_coords.str().c_str());
    const std::vector<double>& ew = cfg_.target_config.gt_extra_width;
    LSF_CHECK(ew.size() == 3, "PointHeadSimple: GT_EXTRA_WIDTH needs 3 values");
    const int64_t N = point_coords.size(0);
    const float* p = point_coords.data<float>();
    std::vector<int32_t> labels(size_t(N), 0);
    for (size_t b = 0; b < gt.size(); ++b) {
        std::vector<Box3D> boxes, enlarged;  // enlarge_box3d: the extra width is added to each size
        for (int64_t g = 0; g < gt[b].count(); ++g) {
            const float* r = gt[b].boxes.data() + g * 7;
            boxes.push_back({r[0], r[1], r[2], r[3], r[4], r[5], r[6]});
            enlarged.push_back({r[0], r[1], r[2], r[3] + ew[0], r[4] + ew[1], r[5] + ew[2], r[6]});
        }
        std::vector<float> xyz;
        std::vector<int64_t> rows;
        for (int64_t i = 0; i < N; ++i)
            if (p[i * 4] == float(b)) {
                xyz.insert(xyz.end(), p + i * 4 + 1, p + i * 4 + 4);
                rows.push_back(i);
            }
        // points_in_boxes: the first box containing each point, -1 for none (z inclusive, x/y strict).
        const std::vector<int32_t> in_box = points_in_boxes(xyz.data(), rows.size(), 3, boxes);
        const std::vector<int32_t> in_big = points_in_boxes(xyz.data(), rows.size(), 3, enlarged);
        for (size_t k = 0; k < rows.size(); ++k) {
            int32_t& l = labels[size_t(rows[k])];
            if (in_box[k] >= 0) l = num_class_ == 1 ? 1 : gt[b].labels[size_t(in_box[k])];
            else if (in_big[k] >= 0) l = -1;  // ignore_flag = fg ^ in_enlarged
        }
    }
    for (int64_t i = 0; i < N; ++i)
        LSF_CHECK(p[i * 4] >= 0 && p[i * 4] < float(gt.size()), "PointHeadSimple: point %lld has batch index %g of %zu",
                  (long long)i, double(p[i * 4]), gt.size());
    return labels;
}

Tensor PointHeadSimple::loss(const PointHeadOutput& out, const std::vector<int32_t>& labels) const {
    const int64_t N = out.point_cls_preds.size(0), C = num_class_;
    LSF_CHECK(int64_t(labels.size()) == N, "PointHeadSimple loss: %zu labels for %lld points", labels.size(),
              (long long)N);
    const DType dt = out.point_cls_preds.dtype();
    double pos = 0;
    for (int32_t l : labels) pos += l > 0;
    const double norm = 1.0 / std::max(pos, 1.0);  // cls_weights /= clamp(pos_normalizer, min=1)
    std::vector<double> one_hot(size_t(N * C), 0.0), w(size_t(N), 0.0);
    for (int64_t i = 0; i < N; ++i) {
        const int32_t l = labels[size_t(i)];
        LSF_CHECK(l >= -1 && l <= C, "PointHeadSimple loss: label %d with %lld classes", l, (long long)C);
        if (l >= 0) w[size_t(i)] = norm;
        if (l > 0) one_hot[size_t(i * C + l - 1)] = 1.0;
    }
    const Tensor focal = sigmoid_focal_loss(out.point_cls_preds, Tensor::from_vector<double>(one_hot, {N, C}).to(dt));
    const Tensor weights = Tensor::from_vector<double>(w, {N, 1}).to(dt);
    return sum(focal * weights) * cfg_.loss_config.loss_weights.point_cls_weight;
}

}  // namespace lsf::det
