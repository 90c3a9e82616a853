// validate_lsf_config (lsf_schema.h): the enumerated values and ranges of the LSF section.
#include <string>

#include "detectors/config/lsf_schema.h"
#include "detectors/lsf/views.h"
#include "lib/core/check.h"

namespace lsf::det {
namespace {

void check(bool ok, const std::string& file, const char* key, const std::string& msg) {
    if (!ok) throw Error("config " + file + ": LSF." + key + ": " + msg);
}

bool one_of(const std::string& v, std::initializer_list<const char*> allowed) {
    for (const char* a : allowed)
        if (v == a) return true;
    return false;
}

}  // namespace

void validate_lsf_config(const LsfConfig& c, const std::string& file) {
    try {
        parse_candidates(c.candidates);
    } catch (const Error& e) {
        check(false, file, "CANDIDATES", e.what());
    }
    check(one_of(c.beam_label, {"auto", "ring", "scan", "kmeans"}), file, "BEAM_LABEL",
          "'" + c.beam_label + "' is not one of auto, ring, scan, kmeans");
    check(one_of(c.selection, {"confidence", "random"}), file, "SELECTION",
          "'" + c.selection + "' is not one of confidence, random");
    check(c.selection_iou_thresh >= 0 && c.selection_iou_thresh < 1, file, "SELECTION_IOU_THRESH", "must be in [0, 1)");
    check(one_of(c.teacher_init, {"augmented", "source_only"}), file, "TEACHER_INIT",
          "'" + c.teacher_init + "' is not one of augmented, source_only");
    check(one_of(c.teacher.mode, {"frozen", "ema"}), file, "TEACHER.MODE",
          "'" + c.teacher.mode + "' is not one of frozen, ema");
    check(c.teacher.ema_momentum >= 0 && c.teacher.ema_momentum <= 1, file, "TEACHER.EMA_MOMENTUM", "must be in [0, 1]");
    check(c.fca.weight >= 0, file, "FCA.WEIGHT", "must be >= 0");
    check(one_of(c.fca.mode, {"roi_pooled", "roi_mask"}), file, "FCA.MODE",
          "'" + c.fca.mode + "' is not one of roi_pooled, roi_mask");
    check(c.gera.weight >= 0, file, "GERA.WEIGHT", "must be >= 0");
    check(c.gera.lambda >= 0, file, "GERA.LAMBDA", "must be >= 0");
    check(c.gera.eps > 0, file, "GERA.EPS", "must be > 0");
}

}  // namespace lsf::det
