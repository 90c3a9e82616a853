// SECONDNetIoU: see second_net_iou.h.
#include "detectors/second_net_iou.h"

#include "detectors/config/config.h"
#include "lib/ops/ops.h"

namespace lsf::det {

SECONDNetIoU::SECONDNetIoU(const DetectorConfig& cfg, Rng& rng)
    : SECONDNet(cfg, rng, "SECONDNetIoU"), sampler_(rng.next_u64()) {
    LSF_CHECK(cfg.model.roi_head.has_value(), "SECONDNetIoU: config %s has no MODEL.ROI_HEAD", cfg.source_file.c_str());
    roi_head_ = register_module("roi_head", std::make_shared<SECONDHead>(*cfg.model.roi_head, grid_, rng));
}

SecondNetIouOutput SECONDNetIoU::forward_iou(const std::vector<const sparse::Voxels*>& frames,
                                             const std::vector<GtBoxes>* gt) {
    SecondNetIouOutput o;
    o.rpn = forward_rpn(frames);
    const PredictedBoxes boxes = dense_head_->predict_boxes(o.rpn.rpn);
    const ProposalNmsConfig& nms = roi_head_->config().nms_config;
    o.proposals = proposal_layer(boxes, is_training() ? nms.train : nms.test);
    const Tensor& bev = o.rpn.backbone_2d.spatial_features_2d;
    if (is_training()) {
        LSF_CHECK(gt != nullptr, "SECONDNetIoU: training forward needs the ground truth (ROI sampling)");
        o.targets = roi_head_->target_layer().forward(o.proposals, *gt, sampler_);
        o.roi = roi_head_->forward(bev, o.targets->rois);
    } else {
        o.roi = roi_head_->forward(bev, o.proposals);
    }
    return o;
}

SecondNetIouLoss SECONDNetIoU::loss(const SecondNetIouOutput& out, const std::vector<GtBoxes>& gt) const {
    LSF_CHECK(out.targets.has_value(), "SECONDNetIoU loss: the forward pass ran in eval mode (no ROI targets)");
    SecondNetIouLoss l;
    l.rpn = SECONDNet::loss(out.rpn, gt);
    l.rcnn_iou = roi_head_->loss(out.roi, *out.targets);
    l.total = l.rpn.total + l.rcnn_iou;
    return l;
}

std::vector<Detections> SECONDNetIoU::post_processing(const SecondNetIouOutput& out) const {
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
