# LSF stage 2 on Waymo (docs/lsf.md; 3DOD-LSF tools/cfgs/waymo_general/secondiou/secondiou.yaml):
# frozen teacher and student from the stage-1 checkpoint, L_det + 1 FCA + 5 GERA, 30 epochs at
# LR 0.0015. The reference trains with 16 frames per step in total; set --batch-size to what the
# machine holds and report it with the result.
#   lsf train --cfg data/cfgs/waymo/lsf_second_iou_stage2.yaml --teacher S1.lsf --pretrained_model S1.lsf
_BASE_CONFIG_: cfgs/waymo/lsf_second_iou_stage1.yaml

LSF:
    TEACHER: {MODE: frozen}
    FCA: {WEIGHT: 1.0, MODE: roi_pooled}
    GERA: {WEIGHT: 5.0}

OPTIMIZATION:
    LR: 0.0015
