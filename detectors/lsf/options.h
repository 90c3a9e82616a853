// The LSF section (detectors/config/lsf_schema.h) as the typed options the method's pieces take:
// enumerations for the string-valued keys and GeraOptions for gera_loss. Unknown names throw
// (validate_lsf_config rejects them earlier, with the config file in the message).
#pragma once
#include "detectors/config/lsf_schema.h"
#include "detectors/lsf/gera.h"
#include "detectors/lsf/teacher.h"
#include "lib/beams/beams.h"

namespace lsf::det {

enum class SelectionMode { Confidence, Random };
enum class FcaMode { RoiPooled, RoiMask };
enum class TeacherInit { Augmented, SourceOnly };

SelectionMode selection_mode(const LsfConfig& c);
FcaMode fca_mode(const LsfConfig& c);
TeacherInit teacher_init(const LsfConfig& c);
TeacherMode teacher_mode(const LsfConfig& c);
GeraOptions gera_options(const LsfConfig& c);
beams::BeamMethod beam_label_method(const LsfConfig& c);  // BEAM_LABEL via beams::beam_method_from_name

}  // namespace lsf::det
