# LSF stage 1, augmentation pre-training (docs/lsf.md; LSF paper Sec. IV-A), demo-sized on simulated
# kitti-like data: sim/second_iou.yaml trained on the CBS-selected beam-downsampled copy of every
# frame (KITTI's candidates 64, 32, 32^, 16, 16^) with L_det alone (FCA and GERA weights 0: no
# teacher). As the LSF KITTI configs: x, y, z only (no intensity) and no gt_sampling (candidate
# views are made from the scan's beams). `lsf train --cfg data/cfgs/sim/lsf_second_iou_stage1.yaml`.
_BASE_CONFIG_: cfgs/sim/second_iou.yaml

DATA_CONFIG:
    DATA_AUGMENTOR:
        DISABLE_AUG_LIST: ['gt_sampling']

    POINT_FEATURE_ENCODING: {
        encoding_type: absolute_coordinates_encoding,
        used_feature_list: ['x', 'y', 'z'],
        src_feature_list: ['x', 'y', 'z', 'intensity'],
    }

LSF:
    CANDIDATES: ['64', '32', '32^', '16', '16^']
    BEAM_LABEL: auto
    CANDIDATE_GT: recount
    SELECTION: confidence
    SELECTION_IOU_THRESH: 0.7
    TEACHER_INIT: augmented
    FCA: {WEIGHT: 0.0, MODE: roi_pooled}
    GERA: {WEIGHT: 0.0}
