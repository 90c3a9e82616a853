# LSF ablation "BDS + CBS + FCA" (LSF paper Table "Ablation study", row 4; docs/lsf.md), demo-sized:
# stage 2 (teacher from the stage-1 checkpoint, frozen) with the feature content alignment alone,
# GERA switched off (weight 0).
#   lsf train --cfg data/cfgs/sim_waymo/lsf_second_iou_fca.yaml --teacher S1.lsf --pretrained_model S1.lsf
_BASE_CONFIG_: cfgs/sim_waymo/lsf_second_iou_stage2.yaml

LSF:
    GERA: {WEIGHT: 0.0}
