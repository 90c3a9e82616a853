# Baseline SN, statistical normalisation (Wang et al., "Train in Germany, Test in the USA", CVPR
# 2020; ST3D normalize_object_size), demo-sized: sim_waymo/second_iou.yaml with every source car resized
# by SIZE_RES = target mean size - source mean size (l, w, h), its points scaled with it about the
# bottom centre. SN uses target-domain statistics (weakly supervised): set SIZE_RES for the pair at
# hand. The shipped value is waymo-like -> kitti-like (data/sensors: 3.89 x 1.62 x 1.53 minus
# 4.80 x 2.11 x 1.79), the same as the Waymo -> KITTI statistics of ST3D and of the LSF reference
# code (da_waymo_general_SN.yaml). docs/configs.md "Baselines".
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

            - NAME: normalize_object_size
              SIZE_RES: [-0.91, -0.49, -0.26]

            - NAME: random_world_flip
              ALONG_AXIS_LIST: ['x', 'y']

            - NAME: random_world_rotation
              WORLD_ROT_ANGLE: [-0.78539816, 0.78539816]

            - NAME: random_world_scaling
              WORLD_SCALE_RANGE: [0.95, 1.05]

