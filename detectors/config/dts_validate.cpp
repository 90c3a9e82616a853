// validate_dts_config (dts_schema.h): DTS's mean-teacher MODEL keys need ST3D's DATA_CONFIG_TAR and
// SELF_TRAIN sections (validate_self_train_config checks those) and values the DTS step
// (detectors/dts/dts_trainer.h) implements.
#include <string>

#include "detectors/config/config.h"
#include "detectors/config/schema.h"
#include "lib/core/check.h"

namespace lsf::det {

void validate_dts_config(const DetectorConfig& c) {
    auto check = [&c](bool ok, const std::string& key, const std::string& msg) {
        if (!ok) throw Error(config_origin(c, key) + ": " + key + ": " + msg);
    };
    const MeanTeacherModelConfig& mt = c.model.mean_teacher;
    const bool any = mt.ema_model_alpha || mt.consistency_loss || mt.inter_graph_threshold || mt.temperature ||
                     mt.graph_matrix_reweight;
    if (!any) return;
    check(mt.ema_model_alpha.has_value(), "MODEL.EMA_MODEL_ALPHA", "missing: DTS's object graph keys need the mean "
          "teacher's momentum (DTS: 0.999)");
    check(c.data_config_tar && c.self_train, "DATA_CONFIG_TAR", "missing: MODEL.EMA_MODEL_ALPHA (DTS's mean teacher) "
          "trains on an unlabelled target: add DATA_CONFIG_TAR and SELF_TRAIN");
    check(*mt.ema_model_alpha >= 0 && *mt.ema_model_alpha <= 1, "MODEL.EMA_MODEL_ALPHA", "must be in [0, 1]");
    check(c.model.name == "SECONDNetIoU", "MODEL.NAME", "'" + c.model.name + "': the DTS step supports SECONDNetIoU "
          "(DTS's SECONDNetIoUMT has the same layers; its object graph reads the IoU head's shared_fc)");
    if (mt.consistency_loss) {
        const ConsistencyLossConfig& w = *mt.consistency_loss;
        check(w.inter_graph_loss_weight >= 0 && w.object_loss_weight >= 0, "MODEL.CONSISTENCY_LOSS",
              "weights must be >= 0");
        check(w.glr_loss_weight >= 0 && w.glr_loss_weight <= 1, "MODEL.CONSISTENCY_LOSS.GLR_loss_weight",
              "must be in [0, 1]");
    }
    if (mt.inter_graph_threshold)
        check(*mt.inter_graph_threshold >= 0 && *mt.inter_graph_threshold <= 1, "MODEL.INTER_GRAPH_THRESHOLD",
              "must be in [0, 1]");
    if (mt.temperature) check(*mt.temperature > 0, "MODEL.TEMPERATURE", "must be > 0");
    const SelfTrainConfig& s = *c.self_train;
    check(s.init_ps.empty() || s.init_ps == "None", "SELF_TRAIN.INIT_PS", "the DTS step makes its pseudo-labels with "
          "the teacher (None only)");
    check(!s.prog_aug.enabled, "SELF_TRAIN.PROG_AUG.ENABLED", "ST3D's curriculum augmentation is not part of the DTS "
          "step (DTS configs: False)");
    check(!s.memory_ensemble.enabled, "SELF_TRAIN.MEMORY_ENSEMBLE.ENABLED", "ST3D's memory ensemble is not part of "
          "the DTS step (DTS configs: False)");
    const DataAugmentorConfig& a = c.data_config_tar->data.data_augmentor;
    for (const AugmentorConfig& e : a.aug_config_list) {
        bool disabled = false;
        for (const std::string& d : a.disable_aug_list) disabled |= d == e.name;
        check(disabled || e.name.rfind("random_world_", 0) == 0 || e.name == "random_beam_upsample" ||
              e.name == "random_beam_downsample", "DATA_CONFIG_TAR.DATA_AUGMENTOR.AUG_CONFIG_LIST",
              "'" + e.name + "': the DTS student view takes beam re-sampling and world flip / rotation / scaling "
              "(DTS disables the object ones for the target: DISABLE_AUG_LIST)");
    }
}

}  // namespace lsf::det
