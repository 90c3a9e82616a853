// validate_dts_config (dts_schema.h): DATA_CONFIG_TAR, SELF_TRAIN and the DTS mean-teacher keys of
// MODEL must come together, with values the DTS step (detectors/dts/dts_trainer.h) implements.
#include <string>

#include "detectors/config/schema.h"
#include "lib/core/check.h"

namespace lsf::det {
namespace {

void check(bool ok, const std::string& file, const std::string& key, const std::string& msg) {
    if (!ok) throw Error("config " + file + ": " + key + ": " + msg);
}

}  // namespace

void validate_dts_config(const DetectorConfig& c) {
    const std::string& f = c.source_file;
    const MeanTeacherModelConfig& mt = c.model.mean_teacher;
    const bool any = c.data_config_tar || c.self_train || mt.ema_model_alpha || mt.consistency_loss ||
                     mt.inter_graph_threshold || mt.temperature || mt.graph_matrix_reweight;
    if (!any) return;
    check(c.data_config_tar.has_value(), f, "DATA_CONFIG_TAR", "missing: SELF_TRAIN and MODEL.EMA_MODEL_ALPHA / "
          "CONSISTENCY_LOSS train on an unlabelled target (DTS); add the target dataset section");
    check(c.self_train.has_value(), f, "SELF_TRAIN", "missing: DATA_CONFIG_TAR needs the SELF_TRAIN section "
          "(pseudo-label thresholds)");
    check(mt.ema_model_alpha.has_value(), f, "MODEL.EMA_MODEL_ALPHA", "missing: the DTS step needs the mean teacher's "
          "momentum (DTS: 0.999; ST3D's teacher-free self-training is not implemented)");
    check(*mt.ema_model_alpha >= 0 && *mt.ema_model_alpha <= 1, f, "MODEL.EMA_MODEL_ALPHA", "must be in [0, 1]");
    check(!c.lsf, f, "LSF", "an LSF section and DATA_CONFIG_TAR (DTS) cannot be combined");
    check(c.model.name == "SECONDNetIoU", f, "MODEL.NAME", "'" + c.model.name + "': the DTS step supports "
          "SECONDNetIoU (DTS's SECONDNetIoUMT has the same layers; its object graph reads the IoU head's shared_fc)");
    if (mt.consistency_loss) {
        const ConsistencyLossConfig& w = *mt.consistency_loss;
        check(w.inter_graph_loss_weight >= 0 && w.object_loss_weight >= 0, f, "MODEL.CONSISTENCY_LOSS",
              "weights must be >= 0");
        check(w.glr_loss_weight >= 0 && w.glr_loss_weight <= 1, f, "MODEL.CONSISTENCY_LOSS.GLR_loss_weight",
              "must be in [0, 1]");
    }
    if (mt.inter_graph_threshold)
        check(*mt.inter_graph_threshold >= 0 && *mt.inter_graph_threshold <= 1, f, "MODEL.INTER_GRAPH_THRESHOLD",
              "must be in [0, 1]");
    if (mt.temperature) check(*mt.temperature > 0, f, "MODEL.TEMPERATURE", "must be > 0");
    const SelfTrainConfig& s = *c.self_train;
    const size_t k = c.class_names.size();
    check(s.score_thresh.size() == k && s.neg_thresh.size() == k, f, "SELF_TRAIN.SCORE_THRESH",
          "SCORE_THRESH and NEG_THRESH need one value per CLASS_NAMES entry (" + std::to_string(k) + ")");
    for (size_t i = 0; i < k; ++i)
        check(s.neg_thresh[i] <= s.score_thresh[i], f, "SELF_TRAIN.NEG_THRESH", "must not exceed SCORE_THRESH");
    check(s.update_pseudo_label_interval >= 1, f, "SELF_TRAIN.UPDATE_PSEUDO_LABEL_INTERVAL", "must be >= 1");
    check(s.tar.use_data, f, "SELF_TRAIN.TAR.USE_DATA", "the DTS step trains on the target: must be True");
    check(s.src.loss_weight >= 0 && s.tar.loss_weight >= 0, f, "SELF_TRAIN.SRC.LOSS_WEIGHT", "weights must be >= 0");
    check(s.init_ps == "None", f, "SELF_TRAIN.INIT_PS", "stored pseudo-label files are not supported (None only)");
    check(!s.prog_aug.enabled, f, "SELF_TRAIN.PROG_AUG.ENABLED", "ST3D's curriculum augmentation is not implemented "
          "(DTS configs: False)");
    check(!s.memory_ensemble.enabled, f, "SELF_TRAIN.MEMORY_ENSEMBLE.ENABLED", "ST3D's memory ensemble is not "
          "implemented (DTS configs: False)");
    const TargetDataConfig& t = *c.data_config_tar;
    check(t.use_pseudo_label, f, "DATA_CONFIG_TAR.USE_PSEUDO_LABEL", "must be True: the target's labels are never "
          "read for training");
    check(t.point_cloud_range == c.data_config.point_cloud_range, f, "DATA_CONFIG_TAR.POINT_CLOUD_RANGE",
          "must equal DATA_CONFIG.POINT_CLOUD_RANGE (one model grid)");
    check(!t.data_processor.empty() && !c.data_config.data_processor.empty() &&
          t.data_processor.back().voxel_size == c.data_config.data_processor.back().voxel_size, f,
          "DATA_CONFIG_TAR.DATA_PROCESSOR", "VOXEL_SIZE must equal DATA_CONFIG's (one model grid)");
    check(t.point_feature_encoding.used_feature_list.size() ==
          c.data_config.point_feature_encoding.used_feature_list.size(), f,
          "DATA_CONFIG_TAR.POINT_FEATURE_ENCODING.used_feature_list", "must have as many features as DATA_CONFIG's");
}

}  // namespace lsf::det
