# LSF stage 2, alignment training (docs/lsf.md; LSF paper Sec. IV-B, IV-C) on the simulated
# waymo-like source: frozen teacher, L = L_det + 1 FCA + 5 GERA on 128 shared ROIs per frame, LR
# 0.0015 as the paper's stage 2. The cross-sensor demo starts it straight from the Source Only
# checkpoint (teacher = student = Source Only, LSF.TEACHER_INIT=source_only; docs/lsf.md "warm start").
#   lsf train --cfg data/cfgs/sim_waymo/lsf_second_iou_stage2.yaml --teacher S.lsf --pretrained_model S.lsf
_BASE_CONFIG_: cfgs/sim_waymo/lsf_second_iou_stage1.yaml

LSF:
    TEACHER: {MODE: frozen, EMA_MOMENTUM: 0.999, EMA_AFTER_STEP: True}
    FCA: {WEIGHT: 1.0, MODE: roi_pooled}
    GERA: {WEIGHT: 5.0, LAMBDA: 1.0, EPS: 1.0, NORMALIZE_PLAN: True, WRAP_HEADING: False, DETACH_BEV: True}

OPTIMIZATION:
    NUM_EPOCHS: 2
    LR: 0.0015
