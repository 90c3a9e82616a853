# LSF stage 2 with PV-RCNN on KITTI (docs/lsf.md): frozen teacher and student from the stage-1
# checkpoint, L_det + 1 FCA + 5 GERA (GERA on the RoI-grid head's shared-FC embeddings of the 128
# shared ROIs), 80 epochs at LR 0.01 (the reference's KITTI PV-RCNN schedule).
#   lsf train --cfg data/cfgs/kitti_models/lsf_pv_rcnn_stage2.yaml --teacher S1.lsf --pretrained_model S1.lsf
_BASE_CONFIG_: cfgs/kitti_models/lsf_pv_rcnn_stage1.yaml

LSF:
    TEACHER: {MODE: frozen}
    FCA: {WEIGHT: 1.0, MODE: roi_pooled}
    GERA: {WEIGHT: 5.0}
