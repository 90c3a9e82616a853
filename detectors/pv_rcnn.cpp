// PVRCNN: see pv_rcnn.h.
#include "detectors/pv_rcnn.h"

#include "detectors/datasets/dataset.h"
#include "detectors/roi_heads/roi_grid_pool.h"
#include "lib/ops/ops.h"

namespace lsf::det {

PVRCNN::PVRCNN(const DetectorConfig& cfg, Rng& rng) : SECONDNet(cfg, rng, "PVRCNN"), sampler_(rng.next_u64()) {
    const ModelConfig& m = cfg.model;
    LSF_CHECK(m.pfe && m.point_head && m.roi_head, "PVRCNN: config %s needs MODEL.PFE, MODEL.POINT_HEAD and "
              "MODEL.ROI_HEAD", cfg.source_file.c_str());
    const std::vector<int>& f = m.backbone_3d.num_filters;
    const int64_t c_raw = int64_t(cfg.data_config.point_feature_encoding.used_feature_list.size());
    pfe_ = register_module("pfe", std::make_shared<VoxelSetAbstraction>(
                                      *m.pfe, grid_, m.map_to_bev.num_bev_features, c_raw,
                                      std::vector<int64_t>{f[0], f[1], f[2], f[3]}, rng));
    const PointHeadConfig& ph = *m.point_head;
    const int64_t num_class = ph.class_agnostic ? 1 : int64_t(cfg.class_names.size());
    const int64_t c_head = ph.use_point_features_before_fusion ? pfe_->num_point_features_before_fusion()
                                                               : pfe_->num_point_features();
    point_head_ = register_module("point_head", std::make_shared<PointHeadSimple>(ph, num_class, c_head, rng));
    roi_head_ = register_module(
        "roi_head", roi_head_cast<PVRCNNHead>(build_roi_head(*m.roi_head, grid_, pfe_->num_point_features(), rng),
                                              "PVRCNN"));
}

TrunkOutput PVRCNN::trunk(const Batch& batch, StageObserver* obs) {
    TrunkOutput t;
    t.rpn = forward_rpn(batch.voxels(), obs);
    begin_stage(obs, "pfe");
    t.keypoints = pfe_->forward(stack_points(batch), t.rpn.backbone_3d, t.rpn.spatial_features);
    const PointFeatures& k = *t.keypoints;
    end_stage(obs, "pfe", {{"point_coords", &k.point_coords}, {"point_features_before_fusion",
                           &k.point_features_before_fusion}, {"point_features", &k.point_features}});
    begin_stage(obs, "point_head");
    t.point_head = point_head_->forward(point_head_->config().use_point_features_before_fusion
                                            ? k.point_features_before_fusion
                                            : k.point_features);
    // PVRCNNHead.roi_grid_pool's input: point_features * point_cls_scores (not detached); tapped as
    // point_features_scored, which the LSF step's GERA pools on the shared ROIs.
    const Tensor& s = t.point_head->point_cls_scores;
    t.point_coords = k.point_coords;
    t.point_features = k.point_features * reshape(s, {s.size(0), 1});
    end_stage(obs, "point_head", {{"point_cls_preds", &t.point_head->point_cls_preds},
                                  {"point_cls_scores", &t.point_head->point_cls_scores},
                                  {"point_features_scored", &t.point_features}});
    return t;
}

PVRCNNOutput PVRCNN::forward_pv(const Batch& batch, const std::vector<GtBoxes>* gt, StageObserver* obs) {
    PVRCNNOutput o;
    o.trunk = trunk(batch, obs);
    begin_stage(obs, "proposal_layer");
    o.proposals = proposals(o.trunk, is_training() ? ProposalMode::train : ProposalMode::test);
    end_stage(obs, "proposal_layer", {}, &o.proposals);
    const Rois* rois = &o.proposals;
    if (is_training()) {
        LSF_CHECK(gt != nullptr, "PVRCNN: training forward needs the ground truth (ROI sampling)");
        begin_stage(obs, "roi_sampling");
        o.targets = sample_rois(o.proposals, *gt, sampler_);
        end_stage(obs, "roi_sampling", {}, &o.targets->rois);
        rois = &o.targets->rois;
    }
    begin_stage(obs, "roi_head");
    o.roi = roi_head_->forward(o.trunk.point_coords, o.trunk.point_features, *rois);
    end_stage(obs, "roi_head", {{"pooled_features", &o.roi.pooled_features}, {"shared_features", &o.roi.shared_features},
                                {"rcnn_cls", &o.roi.rcnn_cls}, {"rcnn_reg", &o.roi.rcnn_reg}}, &o.roi.rois);
    return o;
}

Rois PVRCNN::proposals(const TrunkOutput& t, ProposalMode mode) const {
    const ProposalNmsConfig& nms = roi_head_->config().nms_config;
    return proposal_layer(dense_head_->predict_boxes(t.rpn.rpn), mode == ProposalMode::train ? nms.train : nms.test);
}

RoiTargets PVRCNN::sample_rois(const Rois& proposals, const std::vector<GtBoxes>& gt, Rng& rng) const {
    return roi_head_->target_layer().forward(proposals, gt, rng);
}

Tensor PVRCNN::pool_roi_features(const TrunkOutput& t, const Rois& rois, bool detach_bev) const {
    const Tensor pooled = bev_roi_grid_pool(detach_bev ? t.bev().detach() : t.bev(), rois, grid_, kFcaGridSize);
    return reshape(pooled, {pooled.size(0), -1});  // (B * R, C * 7 * 7)
}

Tensor PVRCNN::roi_head_features(const TrunkOutput& t, const Rois& rois) {
    LSF_CHECK(t.point_coords.defined() && t.point_features.defined(),
              "PVRCNN roi_head_features: the trunk carries no keypoints (not a PV-RCNN trunk)");
    return roi_head_->roi_grid_pool(t.point_coords, t.point_features, rois);
}

Tensor PVRCNN::roi_embeddings(const Tensor& pooled) {
    const int64_t G = roi_head_->config().roi_grid_pool.grid_size, want = roi_head_->pooled_channels() * G * G * G;
    LSF_CHECK(pooled.dim() == 2 && pooled.size(1) == want,
              "PVRCNN roi_embeddings: expected RoI-grid pooled keypoint features (R, %lld) from roi_head_features, "
              "got %s", (long long)want, pooled.str().c_str());
    return roi_head_->embed(pooled);
}

PVRCNNLoss PVRCNN::loss(const PVRCNNOutput& out, const std::vector<GtBoxes>& gt) const {
    LSF_CHECK(out.targets.has_value(), "PVRCNN loss: the forward pass ran in eval mode (no ROI targets)");
    PVRCNNLoss l;
    l.rpn = SECONDNet::loss(out.trunk.rpn, gt);
    const std::vector<int32_t> labels = point_head_->assign_targets(out.trunk.keypoints->point_coords, gt);
    l.point_loss_cls = point_head_->loss(*out.trunk.point_head, labels);
    l.rcnn = roi_head_->loss(out.roi, *out.targets);
    l.total = l.rpn.total + l.point_loss_cls + l.rcnn.total;
    return l;
}

std::vector<Detections> PVRCNN::post_processing(const PVRCNNOutput& out) const {
    return roi_head_->post_processing(out.roi, cfg_.model.post_processing);
}

}  // namespace lsf::det
