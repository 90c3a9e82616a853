# Baseline RBRS, random beam re-sampling (DTS, Hu et al. CVPR 2023), demo-sized: sim_waymo/second_iou.yaml
# with DTS's source augmentation (da-waymo-kitti secondiou_rbd.yaml): each beam b of the scan kept
# with probability BEAM_PROB[b] (DTS's Waymo TOP rows 0..63: 0.53 at the top to 0.15 at the bottom,
# about 17.6 of 64 beams kept), boxes left with fewer than 15 points dropped, then ROS
# s ~ U(0.85, 1.05), object rotation p 0.8 within +-pi/4 and the world flip / rotation / scaling.
# Beam labels: the ring files of simulated data (else scan order, else K-means with BEAM clusters),
# made before the camera-FOV crop. docs/configs.md "Baselines".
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

            - NAME: random_beam_downsample
              BEAM: 64
              FILTER_GT_BOXES: True
              MIN_POINTS_OF_GT: 15
              BEAM_PROB: [0.532386, 0.5530835, 0.530295, 0.5075155, 0.4911735, 0.4841575, 0.4703735, 0.458613, 0.46233, 0.4830745, 0.4381075, 0.4229,
                         0.414903, 0.405715, 0.396594, 0.405042, 0.3918055, 0.370481, 0.370486, 0.3578405, 0.340017, 0.343171, 0.3481505, 0.306295,
                         0.319499, 0.2876225, 0.2845675, 0.2778025, 0.2755555, 0.266948, 0.2397945, 0.229783, 0.231592, 0.2193625, 0.2213705, 0.2126275,
                         0.200208, 0.1758475, 0.1772715, 0.1640345, 0.160751, 0.149885, 0.156518, 0.1246995, 0.1485895, 0.1452645, 0.139593, 0.15828,
                         0.1524965, 0.1420405, 0.1425655, 0.13872, 0.136245, 0.1651625, 0.1467685, 0.147889, 0.14083, 0.1373445, 0.140193, 0.1527495,
                         0.156713, 0.1430685, 0.1531535, 0.1531535]
              PHI_THRESHOLD: 0.03

            - NAME: random_object_scaling
              SCALE_UNIFORM_NOISE: [0.85, 1.05]

            - NAME: random_object_rotation
              ROT_PROB: 0.8
              ROT_UNIFORM_NOISE: [-0.78539816, 0.78539816]

            - NAME: random_world_flip
              ALONG_AXIS_LIST: ['x', 'y']

            - NAME: random_world_rotation
              WORLD_ROT_ANGLE: [-0.78539816, 0.78539816]

            - NAME: random_world_scaling
              WORLD_SCALE_RANGE: [0.95, 1.05]

