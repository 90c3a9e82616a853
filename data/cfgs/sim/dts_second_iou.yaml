# DTS (Hu et al., "Density-Insensitive Unsupervised Domain Adaptation on 3D Object Detection", CVPR
# 2023), demo-sized: sim/second_iou.yaml (x, y, z) adapted to an unlabelled nuScenes-like target as
# DTS's da-waymo-nus_models/secondiou_dts/dts.yaml. A mean teacher (EMA 0.999 of the student) sees
# each target frame as it is and labels it once at the start (score >= 0.5 positive, 0.2..0.5
# ignored); the student sees it through random beam re-sampling (DTS's nuScenes rule: beam
# up-sampling of the 32-beam scan) and world flip / rotation / scaling, and trains on the
# pseudo-labels plus the object graph alignment with the teacher's proposals. The source data is
# not trained on (SELF_TRAIN.SRC.USE_DATA False, as DTS); `--data` still names the labelled source
# (its size sets the epoch length). Start from a Source Only model (docs/dts.md):
#   lsf train --cfg data/cfgs/sim/dts_second_iou.yaml --data SOURCE_ROOT \
#       --set DATA_CONFIG_TAR.DATA_PATH=TARGET_ROOT --pretrained_model SOURCE_ONLY.lsf
# Differences from DTS: 51.2 m front range (flip along x only), 2 epochs (DTS 15), batch 2 (DTS 4).
_BASE_CONFIG_: cfgs/sim/second_iou.yaml

DATA_CONFIG:
    POINT_FEATURE_ENCODING: {
        encoding_type: absolute_coordinates_encoding,
        used_feature_list: ['x', 'y', 'z'],
        src_feature_list: ['x', 'y', 'z', 'intensity'],
    }

DATA_CONFIG_TAR:
    _BASE_CONFIG_: cfgs/dataset_configs/sim_kitti_dataset.yaml
    DATA_PATH: '../data/sim_nuscenes'
    TARGET: True
    USE_PSEUDO_LABEL: True
    FOV_POINTS_ONLY: False
    # nuScenes-like mount 1.84 m vs the Waymo-like source's 2.2 m: the grounds meet (docs/eval.md)
    SHIFT_COOR: [0.0, 0.0, -0.36]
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
              ALONG_AXIS_LIST: ['x']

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
    NUM_EPOCHS: 2
    LR: 0.0015

SELF_TRAIN:
    SRC:
        USE_DATA: False
        USE_GRAD: False
        LOSS_WEIGHT: 1.0
    TAR:
        USE_DATA: True
        LOSS_WEIGHT: 1.0

    SCORE_THRESH: [0.5]
    NEG_THRESH: [0.2]
    UPDATE_PSEUDO_LABEL: [0]
    UPDATE_PSEUDO_LABEL_INTERVAL: 1000
    INIT_PS: None

    PROG_AUG:
        ENABLED: False
        UPDATE_AUG: [5, 10, 20, 25]
        SCALE: 1.1

    MEMORY_ENSEMBLE:
        ENABLED: False
        NAME: consistency_ensemble
        IOU_THRESH: 0.1
        MEMORY_VOTING:
            ENABLED: False
            IGNORE_THRESH: 2
            RM_THRESH: 3
