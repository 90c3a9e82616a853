# Baseline PA-AUG, part-aware augmentation (Choi, Song, Kwak, IROS 2021), demo-sized:
# sim_waymo/second_iou.yaml with PA-AUG-MD3D's `pa_aug` entry after the world augmentations, at the public
# default setting: dropout 1 part p 0.2, swap p 0.2, mix p 0.2, sparse to 40 points p 0.1, noise
# 10 points p 0.1 per part (Car 8 parts). docs/configs.md "Baselines".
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

            - NAME: random_world_flip
              ALONG_AXIS_LIST: ['x', 'y']

            - NAME: random_world_rotation
              WORLD_ROT_ANGLE: [-0.78539816, 0.78539816]

            - NAME: random_world_scaling
              WORLD_SCALE_RANGE: [0.95, 1.05]

            - NAME: pa_aug
              EXP_NAME: 'dropout_p02_swap_p02_mix_p02_sparse40_p01_noise10_p01'
