# LSF stage 1 with PV-RCNN (docs/lsf.md; LSF paper Sec. IV-A), demo-sized on simulated kitti-like
# data: sim/pv_rcnn.yaml trained on the CBS-selected beam-downsampled copy of every frame (KITTI's
# candidates 64, 32, 32^, 16, 16^) with L_det alone (FCA and GERA weights 0: no teacher). As the LSF
# configs: x, y, z only (no intensity) and no gt_sampling; LR 0.01, the reference's PV-RCNN
# stage-1 / Source Only rate. `lsf train --cfg data/cfgs/sim/lsf_pv_rcnn_stage1.yaml`.
_BASE_CONFIG_: cfgs/sim/pv_rcnn.yaml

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

OPTIMIZATION:
    LR: 0.01
