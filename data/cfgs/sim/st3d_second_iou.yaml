# ST3D self-training (Yang et al., CVPR 2021) of the sim/ SECOND-IoU on an unlabelled simulated
# target, sized for 2 CPU cores (docs/self_training.md). Follows ST3D's
# tools/cfgs/da-waymo-kitti_models/secondiou_st3d/secondiou_st3d_car.yaml: pseudo-labels from the
# IoU-rectified score, >= 0.6 positive, 0.2-0.6 ignored, < 0.2 dropped; remade at epoch 0 and every
# 2 epochs; memory ensemble (3-D IoU >= 0.1, the higher score kept) with memory voting (ignored after
# 2 misses, removed after 3); curriculum augmentation (ranges x1.1 at each UPDATE_AUG epoch); the
# source data unused; LR 0.0015. Start it from a source-only checkpoint (--pretrained_model).
# Sized down: 6 epochs on the target (ST3D: 30), UPDATE_AUG at 1, 2, 4, 5 (ST3D: 5, 10, 20, 25 of 30).
# The target defaults to a nuscenes-like root seen by a waymo-like model (SHIFT_COOR z -0.36 m, all
# 360 degrees); `lsf experiment` sets DATA_CONFIG_TAR.DATA_PATH and the target's settings per row
# (TARGET_DATA, docs/experiments.md). Both domains read x, y, z only (ST3D's cross-dataset configs).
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
    SHIFT_COOR: [0.0, 0.0, -0.36]
    FOV_POINTS_ONLY: False
    EVAL_MODE: overall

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

    POINT_FEATURE_ENCODING: {
        encoding_type: absolute_coordinates_encoding,
        used_feature_list: ['x', 'y', 'z'],
        src_feature_list: ['x', 'y', 'z', 'intensity'],
    }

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
