# LSF stage 1 with PV-RCNN on the simulated waymo-like source (docs/lsf.md): sim_waymo/pv_rcnn.yaml
# trained on the CBS-selected beam-downsampled copy of every frame, L_det alone; the reference code's
# Waymo candidates (64, 32, 16^), no gt_sampling, LR 0.01 as sim/lsf_pv_rcnn_stage1.yaml.
_BASE_CONFIG_: cfgs/sim_waymo/pv_rcnn.yaml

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

OPTIMIZATION:
    LR: 0.01
