// The `LSF:` section of a training config (docs/method.md, hyper-parameters; the LSF paper's hyper-parameters with the
// 3DOD-LSF reference code's values): candidate densities, beam labelling, the selection rule, the
// teacher, and the FCA / GERA loss weights and options. Same visit() pattern as schema.h, so
// reading (strict keys), writing, --set and the printed config all cover every key.
// validate_lsf_config checks the enumerated values and ranges (detectors/config/lsf_validate.cpp).
#pragma once
#include <string>
#include <vector>

namespace lsf::det {

struct LsfTeacherConfig {
    std::string mode = "frozen";    // frozen | ema
    double ema_momentum = 0.999;    // theta_T <- m theta_T + (1 - m) theta_S
    bool ema_after_step = true;     // false: before optimizer.step() (the reference's order)
};
template <class V> void visit(LsfTeacherConfig& c, V& v) {
    v("MODE", c.mode);
    v("EMA_MOMENTUM", c.ema_momentum);
    v("EMA_AFTER_STEP", c.ema_after_step);
}

struct LsfFcaConfig {
    double weight = 1.0;            // alpha
    std::string mode = "roi_pooled";  // roi_pooled (paper) | roi_mask (reference code)
};
template <class V> void visit(LsfFcaConfig& c, V& v) {
    v("WEIGHT", c.weight);
    v("MODE", c.mode);
}

struct LsfGeraConfig {
    double weight = 5.0;            // beta
    double lambda = 1.0, eps = 1.0;  // R = I + lambda / (Delta + eps)
    bool normalize_plan = true;     // T = R / sum(R)
    bool wrap_heading = false;      // heading difference wrapped to [0, pi]
    bool detach_bev = true;         // SECOND-IoU: GERA's pooling reads the detached BEV map
};
template <class V> void visit(LsfGeraConfig& c, V& v) {
    v("WEIGHT", c.weight);
    v("LAMBDA", c.lambda);
    v("EPS", c.eps);
    v("NORMALIZE_PLAN", c.normalize_plan);
    v("WRAP_HEADING", c.wrap_heading);
    v("DETACH_BEV", c.detach_bev);
}

struct LsfConfig {
    std::vector<std::string> candidates{"64", "32", "16^"};  // KITTI: 64, 32, 32^, 16, 16^
    std::string beam_label = "auto";      // auto | ring | scan | kmeans (lib/beams)
    std::string selection = "confidence"; // confidence | random
    double selection_iou_thresh = 0.7;    // strict >, 3-D IoU
    std::string teacher_init = "augmented";  // augmented (stage-1 checkpoint) | source_only
    LsfTeacherConfig teacher;
    LsfFcaConfig fca;
    LsfGeraConfig gera;
};
template <class V> void visit(LsfConfig& c, V& v) {
    v("CANDIDATES", c.candidates);
    v("BEAM_LABEL", c.beam_label);
    v("SELECTION", c.selection);
    v("SELECTION_IOU_THRESH", c.selection_iou_thresh);
    v("TEACHER_INIT", c.teacher_init);
    v("TEACHER", c.teacher);
    v("FCA", c.fca);
    v("GERA", c.gera);
}

// Throws lsf::Error "config <file>: LSF.<KEY>: ..." for an unknown enumerated value, a bad
// candidate list, or a value out of range.
void validate_lsf_config(const LsfConfig& c, const std::string& file);

}  // namespace lsf::det
