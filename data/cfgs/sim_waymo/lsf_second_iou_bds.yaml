# LSF ablation "BDS" (LSF paper Table "Ablation study", row 2; docs/lsf.md), demo-sized: stage 1's
# beam-based downsampling with the candidate drawn at random per frame instead of by confidence
# (LSF.SELECTION: random), L_det alone (no FCA, no GERA, no teacher).
_BASE_CONFIG_: cfgs/sim_waymo/lsf_second_iou_stage1.yaml

LSF:
    SELECTION: random
