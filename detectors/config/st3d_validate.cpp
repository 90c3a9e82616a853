// validate_self_train_config (st3d_schema.h): the cross-key checks of DATA_CONFIG_TAR and SELF_TRAIN
// (ST3D self-training, docs/self_training.md).
#include <algorithm>
#include <string>

#include "detectors/config/config.h"
#include "detectors/config/schema.h"
#include "lib/core/check.h"

namespace lsf::det {
namespace {

bool contains(const std::vector<std::string>& v, const std::string& s) {
    return std::find(v.begin(), v.end(), s) != v.end();
}

}  // namespace

void validate_self_train_config(const DetectorConfig& c) {
    auto check = [&c](bool ok, const std::string& key, const std::string& msg) {
        if (!ok) throw Error(config_origin(c, key) + ": " + key + ": " + msg);
    };
    if (!c.self_train && !c.data_config_tar) return;
    check(c.self_train.has_value(), "DATA_CONFIG_TAR", "needs a SELF_TRAIN section (ST3D self-training)");
    check(c.data_config_tar.has_value(), "SELF_TRAIN", "needs DATA_CONFIG_TAR (the unlabelled target dataset)");
    check(!c.lsf, "SELF_TRAIN", "cannot be combined with an LSF section (train the LSF stages first, then "
          "self-train from their checkpoint with --pretrained_model)");
    const SelfTrainConfig& s = *c.self_train;
    const size_t K = c.class_names.size();
    check(s.score_thresh.size() == K, "SELF_TRAIN.SCORE_THRESH", strprintf("needs one value per class (%zu)", K));
    check(s.neg_thresh.empty() || s.neg_thresh.size() == K, "SELF_TRAIN.NEG_THRESH",
          strprintf("needs one value per class (%zu) or none", K));
    for (size_t k = 0; k < K; ++k) {
        check(s.score_thresh[k] >= 0 && s.score_thresh[k] <= 1, "SELF_TRAIN.SCORE_THRESH", "values in [0, 1]");
        if (!s.neg_thresh.empty())
            check(s.neg_thresh[k] >= 0 && s.neg_thresh[k] <= s.score_thresh[k], "SELF_TRAIN.NEG_THRESH",
                  "values in [0, SCORE_THRESH] (boxes between the two become ignore labels)");
    }
    for (int e : s.update_pseudo_label) check(e >= 0, "SELF_TRAIN.UPDATE_PSEUDO_LABEL", "epochs are >= 0");
    check(s.update_pseudo_label_interval >= 1, "SELF_TRAIN.UPDATE_PSEUDO_LABEL_INTERVAL", "must be >= 1");
    const bool init_ps = !s.init_ps.empty() && s.init_ps != "None";
    check(init_ps || std::find(s.update_pseudo_label.begin(), s.update_pseudo_label.end(), 0) != s.update_pseudo_label.end(),
          "SELF_TRAIN.UPDATE_PSEUDO_LABEL", "must contain 0 unless INIT_PS names a pseudo-label file (the first epoch "
          "needs pseudo-labels)");
    check(s.tar.use_data, "SELF_TRAIN.TAR.USE_DATA", "must be True (self-training trains on the target frames)");
    check(s.src.loss_weight >= 0 && s.tar.loss_weight >= 0, "SELF_TRAIN", "LOSS_WEIGHT values must be >= 0");
    const MemoryEnsembleConfig& m = s.memory_ensemble;
    check(m.name == "consistency_ensemble", "SELF_TRAIN.MEMORY_ENSEMBLE.NAME",
          "'" + m.name + "' is not implemented (known: consistency_ensemble)");
    check(m.iou_thresh > 0 && m.iou_thresh <= 1, "SELF_TRAIN.MEMORY_ENSEMBLE.IOU_THRESH", "must be in (0, 1]");
    check(m.memory_voting.ignore_thresh >= 1 && m.memory_voting.rm_thresh >= m.memory_voting.ignore_thresh,
          "SELF_TRAIN.MEMORY_ENSEMBLE.MEMORY_VOTING", "needs 1 <= IGNORE_THRESH <= RM_THRESH");
    check(s.prog_aug.scale > 0, "SELF_TRAIN.PROG_AUG.SCALE", "must be > 0");
    for (int e : s.prog_aug.update_aug) check(e >= 0, "SELF_TRAIN.PROG_AUG.UPDATE_AUG", "epochs are >= 0");

    const DataConfig& t = c.data_config_tar->data;
    check(c.data_config_tar->use_pseudo_label, "DATA_CONFIG_TAR.USE_PSEUDO_LABEL",
          "must be True (the target's training boxes are pseudo-labels)");
    const std::string aug_key = "DATA_CONFIG_TAR.DATA_AUGMENTOR.AUG_CONFIG_LIST";
    for (const AugmentorConfig& a : t.data_augmentor.aug_config_list) {
        if (contains(t.data_augmentor.disable_aug_list, a.name)) continue;
        check(a.name != "gt_sampling", aug_key, "gt_sampling reads the target's labels (its GT database); disable "
              "it for the target (DISABLE_AUG_LIST)");
        const bool dts_beams = c.model.mean_teacher.ema_model_alpha &&  // DTS's student view (dts_validate.cpp)
                               (a.name == "random_beam_upsample" || a.name == "random_beam_downsample");
        check(dts_beams || contains({"random_world_flip", "random_world_rotation", "random_world_scaling",
                                     "random_object_scaling", "random_object_rotation", "normalize_object_size"}, a.name),
              aug_key, "'" + a.name + "' is not supported on pseudo-labelled frames (it may drop or add boxes; "
              "world flip / rotation / scaling and object scaling / rotation / size are)");
    }
    check(t.point_cloud_range == c.data_config.point_cloud_range, "DATA_CONFIG_TAR.POINT_CLOUD_RANGE",
          "must equal DATA_CONFIG.POINT_CLOUD_RANGE (one voxel grid for both domains)");
    check(t.point_feature_encoding.used_feature_list == c.data_config.point_feature_encoding.used_feature_list,
          "DATA_CONFIG_TAR.POINT_FEATURE_ENCODING.used_feature_list",
          "must equal DATA_CONFIG's (the model reads both domains)");
    DetectorConfig tc = c;
    tc.data_config = t;
    check(voxel_processor(tc).voxel_size == voxel_processor(c).voxel_size, "DATA_CONFIG_TAR.DATA_PROCESSOR",
          "VOXEL_SIZE must equal DATA_CONFIG's");
}

}  // namespace lsf::det
