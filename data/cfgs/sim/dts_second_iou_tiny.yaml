# The smallest DTS run, for tests (docs/dts.md): sim/second_iou_tiny.yaml on x, y, z with an
# unlabelled target (DATA_CONFIG_TAR, the same tiny window; DATA_PATH set by the test) seen by the
# student through beam up-sampling of its 32 beams and the world augmentations, DTS's mean-teacher
# and object graph keys, and SELF_TRAIN with a low SCORE_THRESH so that an untrained teacher still
# yields pseudo-labels. 2 epochs at batch 1.
_BASE_CONFIG_: cfgs/sim/second_iou_tiny.yaml

DATA_CONFIG:
    POINT_FEATURE_ENCODING: {
        encoding_type: absolute_coordinates_encoding,
        used_feature_list: ['x', 'y', 'z'],
        src_feature_list: ['x', 'y', 'z', 'intensity'],
    }

DATA_CONFIG_TAR:
    _BASE_CONFIG_: cfgs/dataset_configs/sim_kitti_dataset.yaml
    DATA_PATH: 'set-by-the-test'
    POINT_CLOUD_RANGE: [0, -12.8, -3, 25.6, 12.8, 1]
    FOV_POINTS_ONLY: False
    POINT_FEATURE_ENCODING: {
        encoding_type: absolute_coordinates_encoding,
        used_feature_list: ['x', 'y', 'z'],
        src_feature_list: ['x', 'y', 'z', 'intensity'],
    }
    DATA_AUGMENTOR:
        DISABLE_AUG_LIST: ['placeholder']
        AUG_CONFIG_LIST:
            - NAME: random_beam_upsample
              BEAM: 32
              BEAM_PROB: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5,
                          0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
              PHI_THRESHOLD: 0.03

            - NAME: random_world_flip
              ALONG_AXIS_LIST: ['x']

            - NAME: random_world_rotation
              WORLD_ROT_ANGLE: [-0.3925, 0.3925]

            - NAME: random_world_scaling
              WORLD_SCALE_RANGE: [0.95, 1.05]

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
    EMA_MODEL_ALPHA: 0.999
    CONSISTENCY_LOSS: {
        'inter_graph_loss_weight': 0.3,
        'GLR_loss_weight': 0.4,
        'object_loss_weight': 0.05
    }
    INTER_GRAPH_THRESHOLD: 0.1

OPTIMIZATION:
    NUM_EPOCHS: 2

SELF_TRAIN:
    SCORE_THRESH: [0.3]
    NEG_THRESH: [0.1]
    UPDATE_PSEUDO_LABEL: [0]
    UPDATE_PSEUDO_LABEL_INTERVAL: 1
