DATASET: 'WaymoDataset'
DATA_PATH: '../data/waymo'
PROCESSED_DATA_TAG: 'processed_data'

POINT_CLOUD_RANGE: [-75.2, -75.2, -2, 75.2, 75.2, 4]
MIN_POINTS_OF_GT: 1

DATA_SPLIT: {
    'train': train,
    'test': val
}

SAMPLED_INTERVAL: {
    'train': 2,
    'test': 5
}

INFO_WITH_FAKELIDAR: True

DATA_AUGMENTOR:
    DISABLE_AUG_LIST: ['random_object_scaling', 'random_object_rotation', 'normalize_object_size']
    AUG_CONFIG_LIST:
        - NAME: random_object_scaling
          SCALE_UNIFORM_NOISE: [0.75, 1.05]

        - NAME: normalize_object_size
          SIZE_RES: [-0.16, -0.15, -0.06]

        - NAME: random_object_rotation
          ROT_PROB: 0.8
          ROT_UNIFORM_NOISE: [-0.78539816, 0.78539816]

        - NAME: random_world_flip
          ALONG_AXIS_LIST: ['x', 'y']

        - NAME: random_world_rotation
          WORLD_ROT_ANGLE: [-0.78539816, 0.78539816]

        - NAME: random_world_scaling
          WORLD_SCALE_RANGE: [0.95, 1.05]


POINT_FEATURE_ENCODING: {
    encoding_type: absolute_coordinates_encoding,
    used_feature_list: ['x', 'y', 'z'],
    src_feature_list: ['x', 'y', 'z', 'intensity', 'elongation'],
}


DATA_PROCESSOR:
    - NAME: mask_points_and_boxes_outside_range
      REMOVE_OUTSIDE_BOXES: True

    - NAME: shuffle_points
      SHUFFLE_ENABLED: {
        'train': True,
        'test': True
      }

    - NAME: transform_points_to_voxels
      VOXEL_SIZE: [0.1, 0.1, 0.15]
      MAX_POINTS_PER_VOXEL: 5
      MAX_NUMBER_OF_VOXELS: {
        'train': 80000,
        'test': 90000
      }
