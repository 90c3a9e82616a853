// LSF config -> typed options (options.h).
#include "detectors/lsf/options.h"

#include "lib/core/check.h"

namespace lsf::det {

SelectionMode selection_mode(const LsfConfig& c) {
    if (c.selection == "confidence") return SelectionMode::Confidence;
    if (c.selection == "random") return SelectionMode::Random;
    LSF_FAIL("LSF.SELECTION: unknown '%s' (confidence, random)", c.selection.c_str());
}

FcaMode fca_mode(const LsfConfig& c) {
    if (c.fca.mode == "roi_pooled") return FcaMode::RoiPooled;
    if (c.fca.mode == "roi_mask") return FcaMode::RoiMask;
    LSF_FAIL("LSF.FCA.MODE: unknown '%s' (roi_pooled, roi_mask)", c.fca.mode.c_str());
}

TeacherInit teacher_init(const LsfConfig& c) {
    if (c.teacher_init == "augmented") return TeacherInit::Augmented;
    if (c.teacher_init == "source_only") return TeacherInit::SourceOnly;
    LSF_FAIL("LSF.TEACHER_INIT: unknown '%s' (augmented, source_only)", c.teacher_init.c_str());
}

TeacherMode teacher_mode(const LsfConfig& c) {
    if (c.teacher.mode == "frozen") return TeacherMode::Frozen;
    if (c.teacher.mode == "ema") return TeacherMode::Ema;
    LSF_FAIL("LSF.TEACHER.MODE: unknown '%s' (frozen, ema)", c.teacher.mode.c_str());
}

GeraOptions gera_options(const LsfConfig& c) {
    GeraOptions o;
    o.lambda = c.gera.lambda;
    o.eps = c.gera.eps;
    o.normalize_plan = c.gera.normalize_plan;
    o.wrap_heading = c.gera.wrap_heading;
    return o;
}

beams::BeamMethod beam_label_method(const LsfConfig& c) { return beams::beam_method_from_name(c.beam_label); }

}  // namespace lsf::det
