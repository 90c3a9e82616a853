# PV-RCNN sized for training on 2 CPU cores on simulated kitti-like data (`lsf simulate`), the
# counterpart of sim/second_iou.yaml: the same range, voxels, channels and schedule, plus
#  - VoxelSetAbstraction on 1024 keypoints (KITTI 2048), SA widths halved to the smaller 3-D
#    backbone (x_conv1..4 = 8, 16, 32, 32 channels), 64 fused keypoint features (KITTI 128);
#  - PointHeadSimple CLS_FC [64, 64] (KITTI [256, 256]);
#  - PVRCNNHead on a 4 x 4 x 4 RoI grid (KITTI 6 x 6 x 6) with 32 + 32 channels, FC 128, 64 training
#    ROIs per frame (KITTI 128).
_BASE_CONFIG_: cfgs/kitti_models/pv_rcnn.yaml

CLASS_NAMES: ['Car']

DATA_CONFIG:
    _BASE_CONFIG_: cfgs/dataset_configs/sim_kitti_dataset.yaml

MODEL:
    BACKBONE_3D:
        NUM_FILTERS: [8, 16, 32, 32, 64]

    MAP_TO_BEV:
        NUM_BEV_FEATURES: 128

    BACKBONE_2D:
        LAYER_NUMS: [3, 3]
        NUM_FILTERS: [64, 128]
        NUM_UPSAMPLE_FILTERS: [128, 128]

    DENSE_HEAD:
        ANCHOR_GENERATOR_CONFIG: [
            {
                'class_name': 'Car',
                'anchor_sizes': [[3.9, 1.6, 1.56]],
                'anchor_rotations': [0, 1.57],
                'anchor_bottom_heights': [-1.78],
                'align_center': False,
                'feature_map_stride': 8,
                'matched_threshold': 0.6,
                'unmatched_threshold': 0.45
            }
        ]

    PFE:
        NUM_KEYPOINTS: 1024
        NUM_OUTPUT_FEATURES: 64
        SA_LAYER:
            raw_points:
                MLPS: [[8, 8], [8, 8]]
            x_conv1:
                MLPS: [[8, 8], [8, 8]]
            x_conv2:
                MLPS: [[16, 16], [16, 16]]
            x_conv3:
                MLPS: [[32, 32], [32, 32]]
            x_conv4:
                MLPS: [[32, 32], [32, 32]]

    POINT_HEAD:
        CLS_FC: [64, 64]

    ROI_HEAD:
        SHARED_FC: [128, 128]
        CLS_FC: [128, 128]
        REG_FC: [128, 128]
        NMS_CONFIG:
            TRAIN:
                NMS_PRE_MAXSIZE: 2048
                NMS_POST_MAXSIZE: 256
            TEST:
                NMS_PRE_MAXSIZE: 512
                NMS_POST_MAXSIZE: 100
        ROI_GRID_POOL:
            GRID_SIZE: 4
            MLPS: [[32, 32], [32, 32]]
        TARGET_CONFIG:
            ROI_PER_IMAGE: 64

OPTIMIZATION:
    BATCH_SIZE_PER_GPU: 2
    NUM_EPOCHS: 9  # 5 for SECOND-IoU: the point and RoI-grid heads learn later (README, "PV-RCNN")
