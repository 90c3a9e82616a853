// post_process: see post_processing.h. NMS itself is lib/geometry/nms.h (nms_bev).
#include "detectors/model_utils/post_processing.h"

#include <cmath>

#include "lib/core/check.h"
#include "lib/geometry/nms.h"

namespace lsf::det {
namespace {

double sigmoid(double x) { return x >= 0 ? 1 / (1 + std::exp(-x)) : std::exp(x) / (1 + std::exp(x)); }

NmsConfig nms_config(const NmsSectionConfig& c, double score_thresh) {
    LSF_CHECK(c.nms_type == "nms_gpu" || c.nms_type == "nms_normal", "NMS_TYPE '%s' (nms_gpu or nms_normal)",
              c.nms_type.c_str());
    NmsConfig n;
    n.iou_thresh = c.nms_thresh;
    n.pre_max = c.nms_pre_maxsize;
    n.post_max = c.nms_post_maxsize;
    n.score_thresh = score_thresh;
    n.rotated = c.nms_type == "nms_gpu";
    return n;
}

}  // namespace

Detections post_process(const FramePredictions& p, const PostProcessingConfig& cfg) {
    LSF_CHECK(p.num_boxes >= 0 && p.num_class >= 1 && (p.num_boxes == 0 || (p.cls && p.boxes)),
              "post_process: bad prediction views");
    const int64_t N = p.num_boxes;
    const int C = p.num_class;
    std::vector<Box3D> boxes(static_cast<size_t>(N));
    for (int64_t i = 0; i < N; ++i) {
        const float* b = p.boxes + i * 7;
        boxes[size_t(i)] = {b[0], b[1], b[2], b[3], b[4], b[5], b[6]};
    }
    auto prob = [&](int64_t i, int c) { return p.normalized ? double(p.cls[i * C + c]) : sigmoid(p.cls[i * C + c]); };
    Detections d;
    if (!cfg.nms_config.multi_classes_nms) {
        std::vector<double> score(static_cast<size_t>(N));
        std::vector<int> label(static_cast<size_t>(N));
        for (int64_t i = 0; i < N; ++i) {
            int best = 0;
            for (int c = 1; c < C; ++c)
                if (p.cls[i * C + c] > p.cls[i * C + best]) best = c;
            score[size_t(i)] = prob(i, best);
            label[size_t(i)] = p.labels ? p.labels[i] : best + 1;
        }
        for (int k : nms_bev(boxes, score, nms_config(cfg.nms_config, cfg.score_thresh))) {
            d.boxes.push_back(boxes[size_t(k)]);
            d.scores.push_back(float(cfg.output_raw_score ? p.cls[k * C + label[size_t(k)] - 1] : score[size_t(k)]));
            d.labels.push_back(label[size_t(k)]);
        }
        return d;
    }
    // multi_classes_nms: NMS per class column, results concatenated in class order (as OpenPCDet)
    for (int c = 0; c < C; ++c) {
        std::vector<double> score(static_cast<size_t>(N));
        for (int64_t i = 0; i < N; ++i) score[size_t(i)] = prob(i, c);
        for (int k : nms_bev(boxes, score, nms_config(cfg.nms_config, cfg.score_thresh))) {
            d.boxes.push_back(boxes[size_t(k)]);
            d.scores.push_back(float(score[size_t(k)]));
            d.labels.push_back(c + 1);
        }
    }
    return d;
}

}  // namespace lsf::det
