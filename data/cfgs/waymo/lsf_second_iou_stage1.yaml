# LSF stage 1 on Waymo (docs/lsf.md; 3DOD-LSF tools/cfgs/waymo_general/pretrained/secondiou.yaml):
# SECOND-IoU, Vehicle, on the CBS-selected copy among 64, 32, 16^ (TOP LiDAR rows / stored rings),
# every candidate keeping the full scan's GT (MIN_POINTS_OF_GT 1 on the full cloud), L_det alone,
# 30 epochs at LR 0.003.
_BASE_CONFIG_: cfgs/waymo/second_iou.yaml

LSF:
    CANDIDATES: ['64', '32', '16^']
    BEAM_LABEL: auto
    CANDIDATE_GT: teacher
    SELECTION: confidence
    FCA: {WEIGHT: 0.0}
    GERA: {WEIGHT: 0.0}

OPTIMIZATION:
    LR: 0.003
