# Simulated kitti-like data written by `lsf simulate` (KITTI layout; Car/Pedestrian/Cyclist labels
# only inside the camera's field of view, about +-45 deg, as in KITTI; blank camera images so the
# FOV crop works), cropped for 2-core training. Differences from kitti_dataset.yaml: 51.2 x 51.2 m in
# front (KITTI 70.4 x 80 m), 0.1 m voxels in x/y (KITTI 0.05 m: 4x fewer BEV pixels, coarser
# localisation). gt_sampling as KITTI, from ROOT/lsf_gt_database_train.bin: build it once with
# `lsf gt-database ROOT` (tools/demo_single_domain.sh does).
# FOV_POINTS_ONLY True matters: without it the unlabelled cars beside the car (outside +-45 deg but
# inside the range) are trained as background (measured on the demo: 3D AP_R40 moderate 1.6 -> 28).
DATASET: 'KittiDataset'
DATA_PATH: '../data/sim_kitti'

POINT_CLOUD_RANGE: [0, -25.6, -3, 51.2, 25.6, 1]

DATA_SPLIT: {
    'train': train,
    'test': val
}

INFO_PATH: {
    'train': [kitti_infos_train.pkl],
    'test': [kitti_infos_val.pkl],
}

GET_ITEM_LIST: ["points"]
FOV_POINTS_ONLY: True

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
