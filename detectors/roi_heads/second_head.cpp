// SECONDHead: see second_head.h.
#include "detectors/roi_heads/second_head.h"

#include "detectors/model_utils/pointwise_conv1d.h"
#include "lib/ops/ops.h"
#include "nn/fused/fused_sequential.h"
#include "nn/init.h"

namespace lsf::det {

SECONDHead::SECONDHead(const RoiHeadConfig& cfg, const sparse::GridInfo& grid, Rng& rng)
    : RoIHeadTemplate("SECONDHead", cfg), grid_(grid) {
    const int G = cfg.roi_grid_pool.grid_size;
    int64_t c = int64_t(cfg.roi_grid_pool.in_channel) * G * G;
    shared_fc_layer_ = register_module(
        "shared_fc_layer", std::make_shared<nn::FusedSequential>("SECONDHead.shared_fc_layer"));
    for (size_t k = 0; k < cfg.shared_fc.size(); ++k) {
        shared_fc_layer_->add(std::make_shared<PointwiseConv1d>(c, cfg.shared_fc[k], false, rng));
        shared_fc_layer_->add(std::make_shared<nn::BatchNorm1d>(cfg.shared_fc[k], 1e-5, 0.1));
        shared_fc_layer_->add(std::make_shared<nn::ReLU>());
        c = cfg.shared_fc[k];
        if (k + 1 != cfg.shared_fc.size() && cfg.dp_ratio > 0)
            shared_fc_layer_->add(std::make_shared<nn::Dropout>(cfg.dp_ratio, rng.next_u64()));
    }
    iou_layers_ = register_module(
        "iou_layers", std::make_shared<nn::FusedSequential>("SECONDHead.iou_layers"));  // make_fc_layers
    for (size_t k = 0; k < cfg.iou_fc.size(); ++k) {
        iou_layers_->add(std::make_shared<PointwiseConv1d>(c, cfg.iou_fc[k], false, rng));
        iou_layers_->add(std::make_shared<nn::BatchNorm1d>(cfg.iou_fc[k], 1e-5, 0.1));
        iou_layers_->add(std::make_shared<nn::ReLU>());
        c = cfg.iou_fc[k];
        if (cfg.dp_ratio >= 0 && k == 0) iou_layers_->add(std::make_shared<nn::Dropout>(cfg.dp_ratio, rng.next_u64()));
    }
    iou_layers_->add(std::make_shared<PointwiseConv1d>(c, 1, true, rng));
    for (auto& [name, m] : named_modules())  // init_weights('xavier')
        if (auto* conv = dynamic_cast<PointwiseConv1d*>(m)) {
            nn::xavier_normal_(conv->weight, 1.0, rng);
            if (conv->bias.defined()) nn::constant_(conv->bias, 0.0);
        }
}

Tensor SECONDHead::pool(const Tensor& features, const Rois& rois) const {
    LSF_CHECK(features.dim() == 4 && features.size(1) == cfg_.roi_grid_pool.in_channel,
              "SECONDHead: expected spatial_features_2d (B, %d, H, W), got %s", cfg_.roi_grid_pool.in_channel,
              features.str().c_str());
    return bev_roi_grid_pool(features, rois, grid_, cfg_.roi_grid_pool.grid_size);
}

Tensor SECONDHead::embed(const Tensor& pooled_flat) { return shared_fc_layer_->forward(pooled_flat); }

Tensor SECONDHead::score(const Tensor& embeddings) { return iou_layers_->forward(embeddings); }

RoiHeadOutput SECONDHead::forward(const Tensor& features, const Rois& rois) {
    RoiHeadOutput o;
    o.rois = rois;
    o.pooled_features = pool(features.detach(), rois);  // ST3D roi_grid_pool: spatial_features_2d.detach()
    o.shared_features = embed(reshape(o.pooled_features, {o.pooled_features.size(0), -1}));
    o.rcnn_iou = score(o.shared_features);
    return o;
}

Tensor SECONDHead::loss(const RoiHeadOutput& out, const RoiTargets& t) const {
    const int64_t n = out.rcnn_iou.size(0);
    LSF_CHECK(int64_t(t.cls_labels.size()) == n, "SECONDHead loss: %zu labels for %lld ROIs", t.cls_labels.size(),
              (long long)n);
    LSF_CHECK(cfg_.loss_config.iou_loss == "BinaryCrossEntropy", "SECONDHead: IOU_LOSS '%s' is not implemented",
              cfg_.loss_config.iou_loss.c_str());
    std::vector<float> valid(static_cast<size_t>(n));
    double n_valid = 0;
    for (int64_t i = 0; i < n; ++i) n_valid += valid[size_t(i)] = t.cls_labels[size_t(i)] >= 0 ? 1.f : 0.f;
    std::vector<float> labels(t.cls_labels);
    for (float& l : labels) l = std::max(l, 0.f);  // ignored rows carry weight 0
    Tensor bce = binary_cross_entropy_with_logits(reshape(out.rcnn_iou, {n}), Tensor::from_vector<float>(labels, {n}));
    Tensor l = sum(bce * Tensor::from_vector<float>(valid, {n}));
    return l * (cfg_.loss_config.loss_weights.rcnn_iou_weight / std::max(1.0, n_valid));
}

}  // namespace lsf::det
