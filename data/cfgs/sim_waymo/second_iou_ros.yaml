# Baseline ROS, random object scaling (ST3D, Yang et al. CVPR 2021), demo-sized: sim_waymo/second_iou.yaml
# (the source-only model) with each source car and its points scaled by s ~ U(0.75, 1.05) about its
# bottom centre before the world augmentations. The range is the LSF reference code's ROS baseline
# (3DOD-LSF waymo_general secondiou_ROS.yaml / da_waymo_general_ROS.yaml); ST3D's Waymo -> KITTI
# setting is [0.7, 0.95]. docs/configs.md "Baselines".
_BASE_CONFIG_: cfgs/sim_waymo/second_iou.yaml

DATA_CONFIG:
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

            - NAME: random_object_scaling
              SCALE_UNIFORM_NOISE: [0.75, 1.05]

            - NAME: random_world_flip
              ALONG_AXIS_LIST: ['x', 'y']

            - NAME: random_world_rotation
              WORLD_ROT_ANGLE: [-0.78539816, 0.78539816]

            - NAME: random_world_scaling
              WORLD_SCALE_RANGE: [0.95, 1.05]

