# ST3D self-training of the Waymo SECOND-IoU (waymo/second_iou.yaml) on unlabelled nuScenes frames
# converted to KITTI format (docs/self_training.md), as ST3D's published Waymo -> nuScenes config
# (CVMI-Lab/ST3D tools/cfgs/da-waymo-nus_models/secondiou_st3d/secondiou_st3d.yaml): pseudo-labels
# once, at epoch 0 (>= 0.5 positive, 0.2-0.5 ignored); memory ensemble and curriculum augmentation
# off; the nuScenes augmentations of ST3D's da_nuscenes_dataset.yaml (world flip x/y, rotation
# +-0.3925, scaling [0.95, 1.05]); target points raised 1.8 m, all 360 degrees; 15 epochs, LR 0.0015.
# Start from a Waymo source-only checkpoint (--pretrained_model); set DATA_CONFIG_TAR.DATA_PATH.
_BASE_CONFIG_: cfgs/waymo/second_iou.yaml

DATA_CONFIG_TAR:
    _BASE_CONFIG_: cfgs/dataset_general_configs/da_waymo_general.yaml
    DATASET: 'NuScenesDataset'
    DATA_PATH: '../data/nuscenes_kitti'
    TARGET: True
    USE_PSEUDO_LABEL: True
    SHIFT_COOR: [0.0, 0.0, 1.8]
    FOV_POINTS_ONLY: False
    EVAL_MODE: overall
    MIN_POINTS_OF_GT: 0

    DATA_AUGMENTOR:
        DISABLE_AUG_LIST: ['random_object_scaling', 'random_object_rotation']
        AUG_CONFIG_LIST:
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

    POINT_FEATURE_ENCODING: {
        encoding_type: absolute_coordinates_encoding,
        used_feature_list: ['x', 'y', 'z'],
        src_feature_list: ['x', 'y', 'z', 'intensity'],
    }

OPTIMIZATION:
    NUM_EPOCHS: 15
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
