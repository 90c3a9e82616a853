# LSF stage 2 with PV-RCNN (docs/lsf.md; LSF paper Sec. IV-B, IV-C), demo-sized: teacher and student
# both from the stage-1 checkpoint, the teacher frozen; L = L_det + 1 FCA + 5 GERA on the shared ROIs
# the teacher samples (sim/pv_rcnn.yaml: 64 per frame). FCA aligns the 7 x 7 BEV pooling of
# spatial_features_2d; GERA the RoI-grid head's shared-FC embeddings of the scored keypoints, which
# reaches VSA, the point head and the backbones (3DOD-LSF). 2 epochs at LR 0.0015 (the paper's
# stage 2 for both detectors).
#   lsf train --cfg data/cfgs/sim/lsf_pv_rcnn_stage2.yaml --teacher S1.lsf --pretrained_model S1.lsf
_BASE_CONFIG_: cfgs/sim/lsf_pv_rcnn_stage1.yaml

LSF:
    TEACHER: {MODE: frozen, EMA_MOMENTUM: 0.999, EMA_AFTER_STEP: True}
    FCA: {WEIGHT: 1.0, MODE: roi_pooled}
    GERA: {WEIGHT: 5.0, LAMBDA: 1.0, EPS: 1.0, NORMALIZE_PLAN: True, WRAP_HEADING: False, DETACH_BEV: True}

OPTIMIZATION:
    NUM_EPOCHS: 2
    LR: 0.0015
