// proposal_layer: see roi_head_template.h (class_agnostic_nms without a score threshold).
#include "detectors/roi_heads/roi_head_template.h"

#include "lib/geometry/nms.h"

namespace lsf::det {

Rois proposal_layer(const PredictedBoxes& p, const NmsSectionConfig& nms) {
    LSF_CHECK(!nms.multi_classes_nms, "proposal_layer: MULTI_CLASSES_NMS True is not implemented (nor in OpenPCDet)");
    LSF_CHECK(nms.nms_post_maxsize >= 1, "proposal_layer: NMS_POST_MAXSIZE must be >= 1");
    Rois r;
    r.batch = p.batch;
    r.num_rois = nms.nms_post_maxsize;
    r.boxes.assign(size_t(r.batch * r.num_rois * 7), 0.f);
    r.scores.assign(size_t(r.batch * r.num_rois), 0.f);
    r.labels.assign(size_t(r.batch * r.num_rois), 1);
    NmsConfig nc;
    nc.iou_thresh = nms.nms_thresh;
    nc.pre_max = nms.nms_pre_maxsize;
    nc.post_max = nms.nms_post_maxsize;
    nc.rotated = nms.nms_type == "nms_gpu";
    const int64_t N = p.num_anchors, C = p.num_class;
    for (int64_t b = 0; b < p.batch; ++b) {
        const float* cls = p.cls_logits.data() + b * N * C;
        const float* box = p.boxes.data() + b * N * 7;
        std::vector<Box3D> boxes(static_cast<size_t>(N));
        std::vector<double> score(static_cast<size_t>(N));
        std::vector<int> label(static_cast<size_t>(N));
        for (int64_t i = 0; i < N; ++i) {
            int best = 0;
            for (int64_t c = 1; c < C; ++c)
                if (cls[i * C + c] > cls[i * C + best]) best = int(c);
            score[size_t(i)] = cls[i * C + best];
            label[size_t(i)] = best + 1;
            const float* q = box + i * 7;
            boxes[size_t(i)] = {q[0], q[1], q[2], q[3], q[4], q[5], q[6]};
        }
        const std::vector<int> keep = nms_bev(boxes, score, nc);
        r.count.push_back(int64_t(keep.size()));
        for (size_t k = 0; k < keep.size(); ++k) {
            const int64_t row = b * r.num_rois + int64_t(k);
            std::copy(box + keep[k] * 7, box + keep[k] * 7 + 7, r.boxes.begin() + row * 7);
            r.scores[size_t(row)] = float(score[size_t(keep[k])]);
            r.labels[size_t(row)] = label[size_t(keep[k])];
        }
    }
    return r;
}

}  // namespace lsf::det
