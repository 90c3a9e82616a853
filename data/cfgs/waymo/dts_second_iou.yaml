# DTS (Hu et al., CVPR 2023) for Waymo -> nuScenes at full size: waymo/second_iou.yaml plus DTS's
# da-waymo-nus_models/secondiou_dts/dts.yaml (docs/dts.md): an unlabelled nuScenes target in
# KITTI format (DATA_CONFIG_TAR; points raised 1.8 m as the ST3D protocol, 360 degrees), beam
# up-sampling of its 32 beams for the student, the mean teacher (EMA 0.999) labelling it once
# (score >= 0.5 positive, 0.2..0.5 ignored), object graph alignment 0.3 (GLR 0.4) + object term
# 0.05, 15 epochs at LR 0.0015, source data unused (SELF_TRAIN.SRC.USE_DATA False, as DTS).
# Start from a Source Only model trained on x, y, z:
#   lsf train --cfg data/cfgs/waymo/dts_second_iou.yaml --data WAYMO_ROOT \
#       --set DATA_CONFIG_TAR.DATA_PATH=NUSCENES_KITTI_ROOT --pretrained_model SOURCE_ONLY.lsf
_BASE_CONFIG_: cfgs/waymo/second_iou.yaml

DATA_CONFIG_TAR:
    _BASE_CONFIG_: cfgs/dataset_general_configs/da_waymo_general.yaml
    DATASET: 'KittiDataset'
    DATA_PATH: '../data/nuscenes_kitti'
    TARGET: True
    USE_PSEUDO_LABEL: True
    MIN_POINTS_OF_GT: 0
    SAMPLED_INTERVAL: {'train': 1, 'test': 1}
    INFO_WITH_FAKELIDAR: False
    FOV_POINTS_ONLY: False
    SHIFT_COOR: [0.0, 0.0, 1.8]
    POINT_FEATURE_ENCODING: {
        encoding_type: absolute_coordinates_encoding,
        used_feature_list: ['x', 'y', 'z'],
        src_feature_list: ['x', 'y', 'z', 'intensity'],
    }
    DATA_AUGMENTOR:
        DISABLE_AUG_LIST: ['random_object_scaling', 'random_object_rotation']
        AUG_CONFIG_LIST:
            - NAME: random_beam_upsample
              BEAM: 32
              BEAM_PROB: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5,
                          0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
              PHI_THRESHOLD: 0.03

            - NAME: random_object_scaling
              SCALE_UNIFORM_NOISE: [0.9, 1.1]

            - NAME: random_object_rotation
              ROT_PROB: 0.8
              ROT_UNIFORM_NOISE: [-0.78539816, 0.78539816]

            - NAME: random_world_flip
              ALONG_AXIS_LIST: ['x', 'y']

            - NAME: random_world_rotation
              WORLD_ROT_ANGLE: [-0.3925, 0.3925]

            - NAME: random_world_scaling
              WORLD_SCALE_RANGE: [0.95, 1.05]

MODEL:
    EMA_MODEL_ALPHA: 0.999
    CONSISTENCY_LOSS: {
        'inter_graph_loss_weight': 0.3,
        'GLR_loss_weight': 0.4,
        'object_loss_weight': 0.05
    }
    INTER_GRAPH_THRESHOLD: 0.1

OPTIMIZATION:
    NUM_EPOCHS: 15
    BATCH_SIZE_PER_GPU: 4
    LR: 0.0015

SELF_TRAIN:
    SRC: {USE_DATA: False, USE_GRAD: False, LOSS_WEIGHT: 1.0}
    TAR: {USE_DATA: True, LOSS_WEIGHT: 1.0}
    SCORE_THRESH: [0.5]
    NEG_THRESH: [0.2]
    UPDATE_PSEUDO_LABEL: [0]
    UPDATE_PSEUDO_LABEL_INTERVAL: 1000
    INIT_PS: None
    PROG_AUG: {ENABLED: False, UPDATE_AUG: [5, 10, 20, 25], SCALE: 1.1}
    MEMORY_ENSEMBLE:
        ENABLED: False
        NAME: consistency_ensemble
        IOU_THRESH: 0.1
        MEMORY_VOTING: {ENABLED: False, IGNORE_THRESH: 2, RM_THRESH: 3}
