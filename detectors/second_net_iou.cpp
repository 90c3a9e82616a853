// SECONDNetIoU: see second_net_iou.h.
#include "detectors/second_net_iou.h"

#include "detectors/config/config.h"
#include "detectors/datasets/dataset.h"
#include "lib/ops/ops.h"

namespace lsf::det {

SECONDNetIoU::SECONDNetIoU(const DetectorConfig& cfg, Rng& rng)
    : SECONDNet(cfg, rng, "SECONDNetIoU"), sampler_(rng.next_u64()) {
    LSF_CHECK(cfg.model.roi_head.has_value(), "SECONDNetIoU: config %s has no MODEL.ROI_HEAD", cfg.source_file.c_str());
    roi_head_ = register_module(
        "roi_head", roi_head_cast<SECONDHead>(build_roi_head(*cfg.model.roi_head, grid_, 0, rng), "SECONDNetIoU"));
}

// The composition: trunk -> proposals -> [roi_sampling] -> roi_head, each stage reported to obs.
SECONDNetIoUOutput SECONDNetIoU::forward_iou(const std::vector<const sparse::Voxels*>& frames,
                                             const std::vector<GtBoxes>* gt, StageObserver* obs) {
    SECONDNetIoUOutput o;
    o.trunk.rpn = forward_rpn(frames, obs);
    begin_stage(obs, "proposal_layer");
    o.proposals = proposals(o.trunk, is_training() ? ProposalMode::train : ProposalMode::test);
    end_stage(obs, "proposal_layer", {}, &o.proposals);
    const Rois* rois = &o.proposals;
    if (is_training()) {
        LSF_CHECK(gt != nullptr, "SECONDNetIoU: training forward needs the ground truth (ROI sampling)");
        begin_stage(obs, "roi_sampling");
        o.targets = sample_rois(o.proposals, *gt, sampler_);
        end_stage(obs, "roi_sampling", {}, &o.targets->rois);
        rois = &o.targets->rois;
    }
    begin_stage(obs, "roi_head");
    o.roi = roi_head_->forward(o.trunk.bev(), *rois);
    end_stage(obs, "roi_head", {{"pooled_features", &o.roi.pooled_features}, {"shared_features", &o.roi.shared_features},
                                {"rcnn_iou", &o.roi.rcnn_iou}}, &o.roi.rois);
    return o;
}

TrunkOutput SECONDNetIoU::trunk(const Batch& batch, StageObserver* obs) {
    TrunkOutput t;  // no keypoints: SECOND-IoU's second stage pools the BEV map
    t.rpn = forward_rpn(batch.voxels(), obs);
    return t;
}

Rois SECONDNetIoU::proposals(const TrunkOutput& t, ProposalMode mode) const {
    const ProposalNmsConfig& nms = roi_head_->config().nms_config;
    return proposal_layer(dense_head_->predict_boxes(t.rpn.rpn), mode == ProposalMode::train ? nms.train : nms.test);
}

RoiTargets SECONDNetIoU::sample_rois(const Rois& proposals, const std::vector<GtBoxes>& gt, Rng& rng) const {
    return roi_head_->target_layer().forward(proposals, gt, rng);
}

Tensor SECONDNetIoU::pool_roi_features(const TrunkOutput& t, const Rois& rois, bool detach_bev) const {
    const Tensor pooled = roi_head_->pool(detach_bev ? t.bev().detach() : t.bev(), rois);  // (B * R, C, G, G)
    return reshape(pooled, {pooled.size(0), -1});
}

Tensor SECONDNetIoU::roi_embeddings(const Tensor& pooled) { return roi_head_->embed(pooled); }

SECONDNetIoULoss SECONDNetIoU::loss(const SECONDNetIoUOutput& out, const std::vector<GtBoxes>& gt) const {
    LSF_CHECK(out.targets.has_value(), "SECONDNetIoU loss: the forward pass ran in eval mode (no ROI targets)");
    SECONDNetIoULoss l;
    l.rpn = SECONDNet::loss(out.trunk.rpn, gt);
    l.rcnn_iou = roi_head_->loss(out.roi, *out.targets);
    l.total = l.rpn.total + l.rcnn_iou;
    return l;
}

std::vector<Detections> SECONDNetIoU::post_processing(const SECONDNetIoUOutput& out) const {
    const Rois& r = out.roi.rois;
    const std::vector<float> iou = out.roi.rcnn_iou.to(DType::f32).to_vector<float>();  // (B * R)
    std::vector<Detections> d;
    for (int64_t b = 0; b < r.batch; ++b) {
        FramePredictions f;  // boxes = the ROIs, score = sigmoid(IoU logit), label = the ROI label
        f.cls = iou.data() + b * r.num_rois;
        f.boxes = r.boxes.data() + b * r.num_rois * 7;
        f.labels = r.labels.data() + b * r.num_rois;
        f.num_boxes = r.count[size_t(b)];  // zero-padding rows are not detections
        f.num_class = 1;
        d.push_back(post_process(f, cfg_.model.post_processing));
    }
    return d;
}

}  // namespace lsf::det
