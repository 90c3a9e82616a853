// The mean-teacher keys DTS (Hu et al., CVPR 2023; WoodwindHu/DTS `SECONDNetIoUMT` configs) puts
// directly under MODEL: EMA_MODEL_ALPHA, CONSISTENCY_LOSS, INTER_GRAPH_THRESHOLD, TEMPERATURE,
// GRAPH_MATRIX_REWEIGHT; all absent (and not printed) in every other config. The target dataset and
// the pseudo-label rules are ST3D's DATA_CONFIG_TAR and SELF_TRAIN sections (st3d_schema.h), which
// DTS keeps. Included by schema.h before ModelConfig; same visit() pattern, so reading (strict),
// writing and --set cover every key. validate_dts_config (dts_validate.cpp) checks the combination.
#pragma once
#include <optional>
#include <string>
#include <vector>

namespace lsf::det {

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

}  // namespace lsf::det

namespace lsf::det {
struct DetectorConfig;
// Throws lsf::Error "config <file>: <KEY>: ..." when the MODEL mean-teacher keys are set without
// DATA_CONFIG_TAR / SELF_TRAIN or with values the DTS step does not implement; a no-op without them.
void validate_dts_config(const DetectorConfig& c);
}  // namespace lsf::det
