# The overfit check of `make test` (TrainCli.OverfitsFourFramesAndDetectAgreesWithTest; docs/
# training.md "Tests"): sim/second_iou_tiny.yaml on the 4 dense frames of data/sim_profiles/
# overfit-dense.yaml (2.5 m mount, cars up to 35 m). It trades away all generalisation for
# memorising those frames: no augmentation at all (the list is emptied, so a gt_sampling entry added
# to a base cannot come back), a 35.2 x 28.8 m window (BEV 44 x 36) sized to that profile, anchors
# 2.55 m below the sensor; 80 epochs at LR 0.01 (320 steps, 3D AP_R40 moderate 99.8-100; 60 epochs
# gave 95.9, 40 gave 61). Useless on any other data.
_BASE_CONFIG_: cfgs/sim/second_iou_tiny.yaml

DATA_CONFIG:
    POINT_CLOUD_RANGE: [0, -14.4, -3, 35.2, 14.4, 1]
    DATA_AUGMENTOR:
        DISABLE_AUG_LIST: ['gt_sampling', 'random_world_flip', 'random_world_rotation', 'random_world_scaling']
        AUG_CONFIG_LIST: []

MODEL:
    DENSE_HEAD:
        ANCHOR_GENERATOR_CONFIG: [
            {
                'class_name': 'Car',
                'anchor_sizes': [[3.9, 1.6, 1.56]],
                'anchor_rotations': [0, 1.57],
                'anchor_bottom_heights': [-2.55],
                'align_center': False,
                'feature_map_stride': 8,
                'matched_threshold': 0.6,
                'unmatched_threshold': 0.45
            }
        ]

OPTIMIZATION:
    NUM_EPOCHS: 80
    LR: 0.01
