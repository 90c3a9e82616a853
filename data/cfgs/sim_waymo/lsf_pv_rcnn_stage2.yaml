# LSF stage 2 with PV-RCNN on the simulated waymo-like source (docs/lsf.md): frozen teacher, FCA by
# 7 x 7 BEV pooling, GERA on the RoI-grid head's shared-FC embeddings of the shared ROIs, LR 0.0015.
#   lsf train --cfg data/cfgs/sim_waymo/lsf_pv_rcnn_stage2.yaml --teacher S1.lsf --pretrained_model S1.lsf
_BASE_CONFIG_: cfgs/sim_waymo/lsf_pv_rcnn_stage1.yaml

LSF:
    TEACHER: {MODE: frozen, EMA_MOMENTUM: 0.999, EMA_AFTER_STEP: True}
    FCA: {WEIGHT: 1.0, MODE: roi_pooled}
    GERA: {WEIGHT: 5.0, LAMBDA: 1.0, EPS: 1.0, NORMALIZE_PLAN: True, WRAP_HEADING: False, DETACH_BEV: True}

OPTIMIZATION:
    NUM_EPOCHS: 2
    LR: 0.0015
