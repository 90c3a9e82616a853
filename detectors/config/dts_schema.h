// The config sections of domain-adaptation training on an unlabelled target, with the upstream key
// names: DATA_CONFIG_TAR (the target dataset; ST3D / DTS `tools/cfgs/da-*` configs), SELF_TRAIN
// (ST3D's self-training block, which DTS keeps) and the mean-teacher keys DTS adds to MODEL
// (EMA_MODEL_ALPHA, CONSISTENCY_LOSS, INTER_GRAPH_THRESHOLD; DTS `SECONDNetIoUMT`). Included by
// schema.h after DataConfig; same visit() pattern, so reading (strict), writing and --set cover
// every key. validate_dts_config (detectors/config/dts_validate.cpp) checks values and ranges.
#pragma once
#include <optional>
#include <string>
#include <vector>

namespace lsf::det {

// DATA_CONFIG_TAR: a whole DATA_CONFIG (its own DATA_PATH, augmentation, SHIFT_COOR) plus the
// target flags. With USE_PSEUDO_LABEL the label files of the target are never read for training.
struct TargetDataConfig : DataConfig {
    bool target = true;                    // TARGET
    bool use_pseudo_label = true;          // USE_PSEUDO_LABEL: boxes come from the teacher
    std::vector<std::string> class_names;  // CLASS_NAMES of the target's labels (documentation only:
                                           // pseudo-labels carry the model's CLASS_NAMES)
};
template <class V> void visit(TargetDataConfig& c, V& v) {
    visit(static_cast<DataConfig&>(c), v);
    v("TARGET", c.target);
    v("USE_PSEUDO_LABEL", c.use_pseudo_label);
    v("CLASS_NAMES", c.class_names);
}

// MODEL.CONSISTENCY_LOSS (DTS): the object graph alignment weights (lower-case keys, as upstream).
struct ConsistencyLossConfig {
    double inter_graph_loss_weight = 0.3;  // w: (1 - g) L_inter + g L_GLR is weighted by w
    double glr_loss_weight = 0.4;          // g
    double object_loss_weight = 0.05;      // L_obj weight
};
template <class V> void visit(ConsistencyLossConfig& c, V& v) {
    v("inter_graph_loss_weight", c.inter_graph_loss_weight);
    v("GLR_loss_weight", c.glr_loss_weight);
    v("object_loss_weight", c.object_loss_weight);
}

// The mean-teacher keys DTS puts directly under MODEL (absent in every other config).
struct MeanTeacherModelConfig {
    std::optional<double> ema_model_alpha;          // EMA_MODEL_ALPHA (DTS: 0.999)
    std::optional<ConsistencyLossConfig> consistency_loss;
    std::optional<double> inter_graph_threshold;    // INTER_GRAPH_THRESHOLD: match IoU (DTS: 0.1)
    std::optional<double> temperature;              // TEMPERATURE of the box kernel (DTS default 13)
    std::optional<bool> graph_matrix_reweight;      // GRAPH_MATRIX_REWEIGHT (DTS default True)
};
template <class V> void visit_mean_teacher(MeanTeacherModelConfig& c, V& v) {  // flat: keys of MODEL
    v("EMA_MODEL_ALPHA", c.ema_model_alpha);
    v("CONSISTENCY_LOSS", c.consistency_loss);
    v("INTER_GRAPH_THRESHOLD", c.inter_graph_threshold);
    v("TEMPERATURE", c.temperature);
    v("GRAPH_MATRIX_REWEIGHT", c.graph_matrix_reweight);
}

// SELF_TRAIN (ST3D tools/cfgs/*_st3d.yaml, kept by DTS).
struct SelfTrainSrcConfig {
    bool use_data = false;   // USE_DATA: also train on the labelled source (DTS configs: False)
    bool use_grad = false;   // USE_GRAD
    double loss_weight = 1.0;
};
template <class V> void visit(SelfTrainSrcConfig& c, V& v) {
    v("USE_DATA", c.use_data);
    v("USE_GRAD", c.use_grad);
    v("LOSS_WEIGHT", c.loss_weight);
}
struct SelfTrainTarConfig {
    bool use_data = true;
    double loss_weight = 1.0;
};
template <class V> void visit(SelfTrainTarConfig& c, V& v) {
    v("USE_DATA", c.use_data);
    v("LOSS_WEIGHT", c.loss_weight);
}
struct ProgAugConfig {
    bool enabled = false;
    std::vector<int> update_aug{5, 10, 20, 25};
    double scale = 1.1;
};
template <class V> void visit(ProgAugConfig& c, V& v) {
    v("ENABLED", c.enabled);
    v("UPDATE_AUG", c.update_aug);
    v("SCALE", c.scale);
}
struct MemoryEnsembleNmsConfig {
    std::string nms_type = "nms_gpu";
    bool multi_classes_nms = false;
    int nms_pre_maxsize = 512, nms_post_maxsize = 100;
    double nms_thresh = 0.1;
};
template <class V> void visit(MemoryEnsembleNmsConfig& c, V& v) {
    v("NMS_TYPE", c.nms_type);
    v("MULTI_CLASSES_NMS", c.multi_classes_nms);
    v("NMS_PRE_MAXSIZE", c.nms_pre_maxsize);
    v("NMS_POST_MAXSIZE", c.nms_post_maxsize);
    v("NMS_THRESH", c.nms_thresh);
}
struct MemoryVotingConfig {
    bool enabled = false;
    int ignore_thresh = 2, rm_thresh = 3;
};
template <class V> void visit(MemoryVotingConfig& c, V& v) {
    v("ENABLED", c.enabled);
    v("IGNORE_THRESH", c.ignore_thresh);
    v("RM_THRESH", c.rm_thresh);
}
struct MemoryEnsembleConfig {
    bool enabled = false;
    std::string name = "consistency_ensemble";
    double iou_thresh = 0.1;
    MemoryEnsembleNmsConfig nms_config;
    MemoryVotingConfig memory_voting;
};
template <class V> void visit(MemoryEnsembleConfig& c, V& v) {
    v("ENABLED", c.enabled);
    v("NAME", c.name);
    v("IOU_THRESH", c.iou_thresh);
    v("NMS_CONFIG", c.nms_config);
    v("MEMORY_VOTING", c.memory_voting);
}
struct SelfTrainConfig {
    SelfTrainSrcConfig src;
    SelfTrainTarConfig tar;
    std::vector<double> score_thresh{0.5};   // per class: score >= it = a positive pseudo-label
    std::vector<double> neg_thresh{0.2};     // per class: below it dropped; between the two ignored
    std::vector<int> update_pseudo_label{0};  // epochs (0-based) that regenerate the pseudo-labels
    int update_pseudo_label_interval = 1000;  // and every N-th epoch (epoch > 0)
    std::string init_ps = "None";             // INIT_PS: a stored pseudo-label file (only None here)
    ProgAugConfig prog_aug;
    MemoryEnsembleConfig memory_ensemble;
};
template <class V> void visit(SelfTrainConfig& c, V& v) {
    v("SRC", c.src);
    v("TAR", c.tar);
    v("SCORE_THRESH", c.score_thresh);
    v("NEG_THRESH", c.neg_thresh);
    v("UPDATE_PSEUDO_LABEL", c.update_pseudo_label);
    v("UPDATE_PSEUDO_LABEL_INTERVAL", c.update_pseudo_label_interval);
    v("INIT_PS", c.init_ps);
    v("PROG_AUG", c.prog_aug);
    v("MEMORY_ENSEMBLE", c.memory_ensemble);
}

}  // namespace lsf::det

namespace lsf::det {
struct DetectorConfig;
// Throws lsf::Error "config <file>: <KEY>: ..." when DATA_CONFIG_TAR, SELF_TRAIN or the MODEL
// mean-teacher keys are inconsistent (detectors/config/dts_validate.cpp); a no-op without them.
void validate_dts_config(const DetectorConfig& c);
}  // namespace lsf::det
