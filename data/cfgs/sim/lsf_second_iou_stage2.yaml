# LSF stage 2, alignment training (docs/lsf.md; LSF paper Sec. IV-B, IV-C), demo-sized: teacher and
# student both start from the stage-1 checkpoint, the teacher frozen; L = L_det + 1 FCA + 5 GERA on
# 128 shared ROIs per frame sampled by the teacher. 2 epochs (stage 1: 5) because a stage-2 step
# costs the selection, the teacher and the student forwards; LR 0.0015 as the paper's stage 2.
#   lsf train --cfg data/cfgs/sim/lsf_second_iou_stage2.yaml --teacher S1.lsf --pretrained_model S1.lsf
_BASE_CONFIG_: cfgs/sim/lsf_second_iou_stage1.yaml

LSF:
    TEACHER: {MODE: frozen, EMA_MOMENTUM: 0.999, EMA_AFTER_STEP: True}
    FCA: {WEIGHT: 1.0, MODE: roi_pooled}
    GERA: {WEIGHT: 5.0, LAMBDA: 1.0, EPS: 1.0, NORMALIZE_PLAN: True, WRAP_HEADING: False, DETACH_BEV: True}

OPTIMIZATION:
    NUM_EPOCHS: 2
    LR: 0.0015  # the paper's stage-2 LR for both detectors (stage 1 and Source Only: 0.003)
