# LSF stage 2 on KITTI (docs/lsf.md): frozen teacher and student from the stage-1 checkpoint,
# L_det + 1 FCA + 5 GERA, 80 epochs at LR 0.003 (the reference's KITTI schedule).
#   lsf train --cfg data/cfgs/kitti_models/lsf_second_iou_stage2.yaml --teacher S1.lsf --pretrained_model S1.lsf
_BASE_CONFIG_: cfgs/kitti_models/lsf_second_iou_stage1.yaml

LSF:
    TEACHER: {MODE: frozen}
    FCA: {WEIGHT: 1.0, MODE: roi_pooled}
    GERA: {WEIGHT: 5.0}
