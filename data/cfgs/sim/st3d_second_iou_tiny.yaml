# ST3D self-training on sim/second_iou_tiny.yaml, for tests (tests/apps/test_self_training.cpp):
# the tiny detector, its grid and features on the target too, 2 epochs at batch 1, pseudo-labels at
# epoch 0 and 1, the memory ensemble with voting, curriculum augmentation from epoch 1. Its
# thresholds are for a barely trained model (score >= 0.5 positive, 0.3-0.5 ignored), so the
# pseudo-labels hold boxes of both kinds; set DATA_CONFIG_TAR.DATA_PATH.
_BASE_CONFIG_: cfgs/sim/second_iou_tiny.yaml

DATA_CONFIG_TAR:
    _BASE_CONFIG_: cfgs/dataset_configs/sim_kitti_dataset.yaml
    DATA_PATH: '../data/sim_target'
    POINT_CLOUD_RANGE: [0, -12.8, -3, 25.6, 12.8, 1]
    FOV_POINTS_ONLY: True
    SHIFT_COOR: [0.0, 0.0, 0.1]

    DATA_AUGMENTOR:
        DISABLE_AUG_LIST: ['placeholder']
        AUG_CONFIG_LIST:
            - NAME: random_object_scaling
              SCALE_UNIFORM_NOISE: [0.95, 1.05]

            - NAME: random_object_rotation
              ROT_PROB: 0.8
              ROT_UNIFORM_NOISE: [-0.38539816, 0.38539816]

            - NAME: random_world_flip
              ALONG_AXIS_LIST: ['x']

            - NAME: random_world_scaling
              WORLD_SCALE_RANGE: [0.97, 1.03]

    POINT_FEATURE_ENCODING: {
        encoding_type: absolute_coordinates_encoding,
        used_feature_list: ['x', 'y', 'z', 'intensity'],
        src_feature_list: ['x', 'y', 'z', 'intensity'],
    }

    DATA_PROCESSOR:
        - NAME: mask_points_and_boxes_outside_range
          REMOVE_OUTSIDE_BOXES: True

        - NAME: shuffle_points
          SHUFFLE_ENABLED: {
            'train': True,
            'test': False
          }

        - NAME: transform_points_to_voxels
          VOXEL_SIZE: [0.1, 0.1, 0.1]
          MAX_POINTS_PER_VOXEL: 5
          MAX_NUMBER_OF_VOXELS: {
            'train': 16000,
            'test': 20000
          }

OPTIMIZATION:
    NUM_EPOCHS: 2

SELF_TRAIN:
    SCORE_THRESH: [0.5]
    NEG_THRESH: [0.3]
    UPDATE_PSEUDO_LABEL: [0]
    UPDATE_PSEUDO_LABEL_INTERVAL: 1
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
        UPDATE_AUG: [1]
        SCALE: 1.1
    MEMORY_ENSEMBLE:
        ENABLED: True
        NAME: consistency_ensemble
        IOU_THRESH: 0.1
        MEMORY_VOTING:
            ENABLED: True
            IGNORE_THRESH: 2
            RM_THRESH: 3
