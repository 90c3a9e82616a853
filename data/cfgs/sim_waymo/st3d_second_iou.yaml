# ST3D self-training (docs/self_training.md) of the 360-degree waymo-like SECOND-IoU
# (sim_waymo/second_iou.yaml) on an unlabelled simulated target read the same way (360 degrees,
# +-51.2 m, x, y, z; default: nuscenes-like, SHIFT_COOR z -0.36 m). The recipe of
# sim/st3d_second_iou.yaml (ST3D's Waymo -> KITTI car config sized down: 0.6 / 0.2, rounds every
# 2 epochs, memory ensemble + voting, PROG_AUG at epochs 1, 2, 4, 5 of 6, LR 0.0015), the target
# augmented without gt_sampling (it would read target labels). Start it from a
# sim_waymo/second_iou.yaml checkpoint (--pretrained_model); set DATA_CONFIG_TAR.DATA_PATH.
_BASE_CONFIG_: cfgs/sim_waymo/second_iou.yaml

DATA_CONFIG_TAR:
    _BASE_CONFIG_: cfgs/dataset_configs/sim_waymo_dataset.yaml
    DATA_PATH: '../data/sim_nuscenes'
    TARGET: True
    USE_PSEUDO_LABEL: True
    SHIFT_COOR: [0.0, 0.0, -0.36]

    DATA_AUGMENTOR:
        DISABLE_AUG_LIST: ['placeholder']
        AUG_CONFIG_LIST:
            - NAME: random_object_scaling
              SCALE_UNIFORM_NOISE: [0.95, 1.05]

            - NAME: random_object_rotation
              ROT_PROB: 0.8
              ROT_UNIFORM_NOISE: [-0.38539816, 0.38539816]

            - NAME: random_world_flip
              ALONG_AXIS_LIST: ['x', 'y']

            - NAME: random_world_rotation
              WORLD_ROT_ANGLE: [-0.78539816, 0.78539816]

            - NAME: random_world_scaling
              WORLD_SCALE_RANGE: [0.97, 1.03]

OPTIMIZATION:
    NUM_EPOCHS: 6
    LR: 0.0015

SELF_TRAIN:
    SCORE_THRESH: [0.6]
    NEG_THRESH: [0.2]
    UPDATE_PSEUDO_LABEL: [0]
    UPDATE_PSEUDO_LABEL_INTERVAL: 2
    INIT_PS: None
    SRC:
        USE_DATA: False
        USE_GRAD: False
        LOSS_WEIGHT: 1.0
    TAR:
        USE_DATA: True
        LOSS_WEIGHT: 1.0

    PROG_AUG:
        ENABLED: True
        UPDATE_AUG: [1, 2, 4, 5]
        SCALE: 1.1

    MEMORY_ENSEMBLE:
        ENABLED: True
        NAME: consistency_ensemble
        IOU_THRESH: 0.1

        MEMORY_VOTING:
            ENABLED: True
            IGNORE_THRESH: 2
            RM_THRESH: 3
