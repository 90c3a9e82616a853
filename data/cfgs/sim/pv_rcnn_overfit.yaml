# The PV-RCNN overfit check (docs/training.md "Tests"), the counterpart of sim/second_iou_overfit.yaml:
# sim/pv_rcnn.yaml shrunk to sim/second_iou_tiny.yaml's trunk (3-D channels 4-8-16-16-32, 2-D blocks
# of one layer, 32/64 channels) on the 4 dense frames of data/sim_profiles/overfit-dense.yaml: no
# augmentation at all, the same 35.2 x 28.8 m window and anchors 2.55 m below the sensor, 512
# keypoints, small SA widths, a 4 x 4 x 4 RoI grid with 16 + 16 channels, FC 64, no dropout, batch 1.
# It memorises those frames and is useless on any other data.
_BASE_CONFIG_: cfgs/sim/pv_rcnn.yaml

DATA_CONFIG:
    POINT_CLOUD_RANGE: [0, -14.4, -3, 35.2, 14.4, 1]
    DATA_AUGMENTOR:
        DISABLE_AUG_LIST: ['gt_sampling', 'random_world_flip', 'random_world_rotation', 'random_world_scaling']
        AUG_CONFIG_LIST: []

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
                'anchor_bottom_heights': [-2.55],
                'align_center': False,
                'feature_map_stride': 8,
                'matched_threshold': 0.6,
                'unmatched_threshold': 0.45
            }
        ]

    PFE:
        NUM_KEYPOINTS: 512
        NUM_OUTPUT_FEATURES: 32
        SA_LAYER:
            raw_points:
                MLPS: [[8, 8], [8, 8]]
            x_conv1:
                MLPS: [[4, 4], [4, 4]]
            x_conv2:
                MLPS: [[8, 8], [8, 8]]
            x_conv3:
                MLPS: [[16, 16], [16, 16]]
            x_conv4:
                MLPS: [[16, 16], [16, 16]]

    POINT_HEAD:
        CLS_FC: [32, 32]

    ROI_HEAD:
        SHARED_FC: [64, 64]
        CLS_FC: [64, 64]
        REG_FC: [64, 64]
        DP_RATIO: 0.0
        ROI_GRID_POOL:
            GRID_SIZE: 4
            MLPS: [[16, 16], [16, 16]]
        TARGET_CONFIG:
            ROI_PER_IMAGE: 64

OPTIMIZATION:
    BATCH_SIZE_PER_GPU: 1
    NUM_EPOCHS: 80
    LR: 0.01
