# Simulated waymo-like data written by `lsf simulate` (KITTI layout, labels all around the car as on
# Waymo), cropped for 2-core training: 360 degrees out to +-51.2 m (Waymo configs: +-75.2 m), voxels
# 0.1 x 0.1 x 0.15 m as Waymo's. The origin is the sensor (the simulator's convention), so the ground
# lies near -2.2 m; z spans 2 m below to 4 m above it, as Waymo's [-2, 4] around its ground-level
# origin: the urban scenes' slopes put 1 % of the car bottoms below -3.78 m and 1 % of the tops
# above 1.42 m within 51.2 m (a KITTI-style [-3, 1] cut 12 % of the bottoms). x, y, z features as the LSF Waymo configs. The evaluation counts only the
# objects inside the range (TEST.EVAL_IN_RANGE, docs/eval.md): the simulator labels cars out to 75 m,
# which a +-51.2 m model cannot see. gt_sampling from ROOT/lsf_gt_database_train.bin (`lsf gt-database`).
DATASET: 'KittiDataset'
DATA_PATH: '../data/sim_waymo'

POINT_CLOUD_RANGE: [-51.2, -51.2, -4.2, 51.2, 51.2, 1.8]

DATA_SPLIT: {
    'train': train,
    'test': val
}

INFO_PATH: {
    'train': [kitti_infos_train.pkl],
    'test': [kitti_infos_val.pkl],
}

GET_ITEM_LIST: ["points"]
FOV_POINTS_ONLY: False
EVAL_MODE: overall
TEST:
    EVAL_IN_RANGE: True

DATA_AUGMENTOR:
    DISABLE_AUG_LIST: ['placeholder']
    AUG_CONFIG_LIST:
        - NAME: gt_sampling
          USE_ROAD_PLANE: True
          DB_INFO_PATH:
              - lsf_gt_database_train.bin
          PREPARE: {
             filter_by_min_points: ['Car:5', 'Pedestrian:5', 'Cyclist:5'],
             filter_by_difficulty: [-1],
          }

          SAMPLE_GROUPS: ['Car:15','Pedestrian:15', 'Cyclist:15']
          NUM_POINT_FEATURES: 4
          DATABASE_WITH_FAKELIDAR: False
          REMOVE_EXTRA_WIDTH: [0.0, 0.0, 0.0]
          LIMIT_WHOLE_SCENE: True

        - NAME: random_world_flip
          ALONG_AXIS_LIST: ['x', 'y']

        - NAME: random_world_rotation
          WORLD_ROT_ANGLE: [-0.78539816, 0.78539816]

        - NAME: random_world_scaling
          WORLD_SCALE_RANGE: [0.95, 1.05]

POINT_FEATURE_ENCODING: {
    encoding_type: absolute_coordinates_encoding,
    used_feature_list: ['x', 'y', 'z'],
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
      VOXEL_SIZE: [0.1, 0.1, 0.15]
      MAX_POINTS_PER_VOXEL: 5
      MAX_NUMBER_OF_VOXELS: {
        'train': 60000,
        'test': 60000
      }
