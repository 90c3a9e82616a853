# LSF ablation "BDS + CBS + GERA" (LSF paper Table "Ablation study", row 5; docs/lsf.md), demo-sized:
# stage 2 (teacher from the stage-1 checkpoint, frozen) with the graph-based embedding relationship
# alignment alone, FCA switched off (weight 0).
#   lsf train --cfg data/cfgs/sim_waymo/lsf_second_iou_gera.yaml --teacher S1.lsf --pretrained_model S1.lsf
_BASE_CONFIG_: cfgs/sim_waymo/lsf_second_iou_stage2.yaml

LSF:
    FCA: {WEIGHT: 0.0}
