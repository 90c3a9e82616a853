// The ST3D self-training sections of a training config (Yang et al., "ST3D: Self-training for
// Unsupervised Domain Adaptation on 3D Object Detection", CVPR 2021; CVMI-Lab/ST3D
// tools/cfgs/da-*/secondiou_st3d/*.yaml): DATA_CONFIG_TAR, the unlabelled target dataset (a
// DATA_CONFIG plus ST3D's TARGET / USE_PSEUDO_LABEL flags), and SELF_TRAIN (pseudo-label score
// rules, update epochs, source / target use, memory ensemble, curriculum augmentation). Same
// visit() pattern as schema.h (strict keys, --set, printing). Included by schema.h after DataConfig.
#pragma once
#include <string>
#include <vector>

namespace lsf::det {

struct TargetDataConfig {  // DATA_CONFIG_TAR
    DataConfig data;               // every DATA_CONFIG key; its labels are never read
    bool target = true;            // TARGET (ST3D marks the target dataset; informational)
    bool use_pseudo_label = true;  // USE_PSEUDO_LABEL (must be True: training boxes are pseudo-labels)
};
template <class V> void visit(TargetDataConfig& c, V& v) {
    visit(c.data, v);
    v("TARGET", c.target);
    v("USE_PSEUDO_LABEL", c.use_pseudo_label);
}

struct SelfTrainSideConfig {  // SELF_TRAIN.SRC / SELF_TRAIN.TAR
    bool use_data = false;     // USE_DATA
    bool use_grad = false;     // USE_GRAD (SRC only): False = the source loss is forwarded, its gradient dropped
    double loss_weight = 1.0;  // LOSS_WEIGHT
};
template <class V> void visit(SelfTrainSideConfig& c, V& v) {
    v("USE_DATA", c.use_data);
    v("USE_GRAD", c.use_grad);
    v("LOSS_WEIGHT", c.loss_weight);
}

struct MemoryVotingConfig {
    bool enabled = false;
    int ignore_thresh = 2;  // an unmatched box with this many misses becomes an ignore label
    int rm_thresh = 3;      // ... and is removed at this many
};
template <class V> void visit(MemoryVotingConfig& c, V& v) {
    v("ENABLED", c.enabled);
    v("IGNORE_THRESH", c.ignore_thresh);
    v("RM_THRESH", c.rm_thresh);
}

struct MemoryEnsembleConfig {
    bool enabled = false;
    std::string name = "consistency_ensemble";  // the one ensemble implemented
    double iou_thresh = 0.1;                    // 3-D IoU >= matches an old and a new box
    MemoryVotingConfig memory_voting;
};
template <class V> void visit(MemoryEnsembleConfig& c, V& v) {
    v("ENABLED", c.enabled);
    v("NAME", c.name);
    v("IOU_THRESH", c.iou_thresh);
    v("MEMORY_VOTING", c.memory_voting);
}

struct ProgAugConfig {  // curriculum data augmentation
    bool enabled = false;
    std::vector<int> update_aug{5, 10, 20, 25};  // at the start of these epochs the ranges widen
    double scale = 1.1;                          // half-width factor per update (cumulative)
};
template <class V> void visit(ProgAugConfig& c, V& v) {
    v("ENABLED", c.enabled);
    v("UPDATE_AUG", c.update_aug);
    v("SCALE", c.scale);
}

struct SelfTrainConfig {  // SELF_TRAIN
    std::vector<double> score_thresh{0.6};  // per class: score >= positive, below: ignore label
    std::vector<double> neg_thresh{0.2};    // per class: score < dropped ([] = keep all)
    std::vector<int> update_pseudo_label{0};  // epochs (0-based) at whose start pseudo-labels are made
    int update_pseudo_label_interval = 2;     // ... and every epoch e > 0 with e % interval == 0
    std::string init_ps = "None";             // a pseudo-label file for epoch 0 (None = none)
    SelfTrainSideConfig src{false, false, 1.0};
    SelfTrainSideConfig tar{true, false, 1.0};
    ProgAugConfig prog_aug;
    MemoryEnsembleConfig memory_ensemble;
};
template <class V> void visit(SelfTrainConfig& c, V& v) {
    v("SCORE_THRESH", c.score_thresh);
    v("NEG_THRESH", c.neg_thresh);
    v("UPDATE_PSEUDO_LABEL", c.update_pseudo_label);
    v("UPDATE_PSEUDO_LABEL_INTERVAL", c.update_pseudo_label_interval);
    v("INIT_PS", c.init_ps);
    v("SRC", c.src);
    v("TAR", c.tar);
    v("PROG_AUG", c.prog_aug);
    v("MEMORY_ENSEMBLE", c.memory_ensemble);
}

}  // namespace lsf::det

namespace lsf::det {
struct DetectorConfig;
// Throws lsf::Error naming the config (or the --set that set the key) and the key: SELF_TRAIN
// without DATA_CONFIG_TAR or the other way round, with an LSF section, per-class thresholds that do
// not match CLASS_NAMES or are out of order, no pseudo-labels for the first epoch, an unknown
// ensemble, a target augmentation that needs target labels (gt_sampling) or changes the box count,
// a target grid or feature list unlike DATA_CONFIG's (the model reads both).
void validate_self_train_config(const DetectorConfig& c);
}  // namespace lsf::det
