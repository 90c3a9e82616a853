# DTS (Hu et al., "Density-Insensitive Unsupervised Domain Adaptation on 3D Object Detection", CVPR
# 2023) of the 360-degree waymo-like SECOND-IoU (sim_waymo/second_iou.yaml) on an unlabelled
# simulated target read the same way (360 degrees, +-51.2 m, x, y, z; default: nuscenes-like,
# SHIFT_COOR z -0.36 m): the recipe of sim/dts_second_iou.yaml (DTS's Waymo -> nuScenes config:
# beam up-sampling of 32 beams for the student, world flip along x and y, EMA 0.999, one round of
# pseudo-labels 0.5 / 0.2, OGA 0.3 / GLR 0.4 / object 0.05), 2 epochs at LR 0.0015 (DTS: 15). Start
# it from a sim_waymo/second_iou.yaml checkpoint (--pretrained_model); set DATA_CONFIG_TAR.DATA_PATH
# (docs/dts.md).
_BASE_CONFIG_: cfgs/sim_waymo/second_iou.yaml

DATA_CONFIG_TAR:
    _BASE_CONFIG_: cfgs/dataset_configs/sim_waymo_dataset.yaml
    DATA_PATH: '../data/sim_nuscenes'
    TARGET: True
    USE_PSEUDO_LABEL: True
    # nuScenes-like mount 1.84 m vs the Waymo-like source's 2.2 m: the grounds meet (docs/eval.md)
    SHIFT_COOR: [0.0, 0.0, -0.36]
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
