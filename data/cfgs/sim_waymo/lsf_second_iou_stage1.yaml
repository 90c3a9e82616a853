# LSF stage 1, augmentation pre-training (docs/lsf.md; LSF paper Sec. IV-A) on the simulated
# waymo-like source: sim_waymo/second_iou.yaml trained on the CBS-selected beam-downsampled copy of
# every frame with L_det alone (FCA and GERA weights 0: no teacher). The candidates are the reference
# code's Waymo set (64, 32, 16^); no gt_sampling (candidate views are made from the scan's beams).
#   lsf train --cfg data/cfgs/sim_waymo/lsf_second_iou_stage1.yaml --data ROOT
_BASE_CONFIG_: cfgs/sim_waymo/second_iou.yaml

DATA_CONFIG:
    DATA_AUGMENTOR:
        DISABLE_AUG_LIST: ['gt_sampling']

LSF:
    CANDIDATES: ['64', '32', '16^']
    BEAM_LABEL: auto
    CANDIDATE_GT: recount
    SELECTION: confidence
    SELECTION_IOU_THRESH: 0.7
    TEACHER_INIT: augmented
    FCA: {WEIGHT: 0.0, MODE: roi_pooled}
    GERA: {WEIGHT: 0.0}
