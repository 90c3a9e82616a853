# The smallest SECOND-IoU that still has every stage, for tests: a 25.6 x 25.6 m window (BEV
# 32 x 32), 0.1 m voxels, 3-D channels 4-8-16-16-32, one layer per 2-D block of 32/64 channels,
# IoU head FC 64, Car only, no gt_sampling, 20 epochs at batch 1. It trades away nearly all
# capacity and range: it can memorise a few frames, not generalise (sim/second_iou.yaml trains a
# usable detector). Tests depend on it, so it pins every key it takes from sim_kitti_dataset.yaml
# (range, augmentations, voxels) instead of inheriting sim/second_iou.yaml, which the demo tunes;
# the rest is OpenPCDet's published kitti_models/second_iou.yaml.
_BASE_CONFIG_: cfgs/kitti_models/second_iou.yaml

CLASS_NAMES: ['Car']

DATA_CONFIG:
    _BASE_CONFIG_: cfgs/dataset_configs/sim_kitti_dataset.yaml
    POINT_CLOUD_RANGE: [0, -12.8, -3, 25.6, 12.8, 1]
    FOV_POINTS_ONLY: True

    DATA_AUGMENTOR:
        DISABLE_AUG_LIST: ['placeholder']
        AUG_CONFIG_LIST:
            - NAME: random_world_flip
              ALONG_AXIS_LIST: ['x']

            - NAME: random_world_rotation
              WORLD_ROT_ANGLE: [-0.78539816, 0.78539816]

            - NAME: random_world_scaling
              WORLD_SCALE_RANGE: [0.95, 1.05]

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

MODEL:
    BACKBONE_3D:
        NUM_FILTERS: [4, 8, 16, 16, 32]

    MAP_TO_BEV:
        NUM_BEV_FEATURES: 64

    BACKBONE_2D:
        LAYER_NUMS: [1, 1]
        NUM_FILTERS: [32, 64]
        NUM_UPSAMPLE_FILTERS: [64, 64]

    DENSE_HEAD:
        ANCHOR_GENERATOR_CONFIG: [
            {
                'class_name': 'Car',
                'anchor_sizes': [[3.9, 1.6, 1.56]],
                'anchor_rotations': [0, 1.57],
                'anchor_bottom_heights': [-1.78],
                'align_center': False,
                'feature_map_stride': 8,
                'matched_threshold': 0.6,
                'unmatched_threshold': 0.45
            }
        ]

    ROI_HEAD:
        SHARED_FC: [64, 64]
        IOU_FC: [64, 64]
        NMS_CONFIG:
            TRAIN:
                NMS_PRE_MAXSIZE: 2048
                NMS_POST_MAXSIZE: 256
            TEST:
                NMS_PRE_MAXSIZE: 512
                NMS_POST_MAXSIZE: 100
        ROI_GRID_POOL:
            IN_CHANNEL: 128

OPTIMIZATION:
    BATCH_SIZE_PER_GPU: 1
    NUM_EPOCHS: 20
