# SECOND-IoU sized for training on 2 CPU cores on simulated kitti-like data (`lsf simulate`).
# Starts from the published KITTI SECOND-IoU and trades away, for ~1/100 of its compute:
#  - range: 51.2 x 51.2 m in front of the car (KITTI 70.4 x 80 m); no objects farther than 51 m;
#  - voxels 0.1 m in x/y (KITTI 0.05 m): 4x fewer BEV pixels, coarser localisation (hurts IoU 0.7);
#  - channels: 3-D backbone 8-16-32-32-64 (KITTI 16-32-64-64-128), 2-D backbone 3+3 layers of
#    64/128 (KITTI 5+5 of 128/256), IoU head FC 128 (KITTI 256): less capacity for hard cases;
#  - Car only; gt_sampling Car:15 (KITTI 20) from `lsf gt-database`;
#  - camera-FOV crop as KITTI (FOV_POINTS_ONLY True): labels exist only in front of the car;
#  - 5 epochs at batch 2 on 1,600 simulated frames (4,000 steps; KITTI: 80 epochs of 3,712 frames
#    at batch 4 x 8 GPUs), fewer proposals (train NMS 2048 -> 256).
# `make demo-single` trains it (tools/demo_single_domain.sh): Car 3D AP_R40 moderate ~80 at IoU 0.7 on the simulated
# validation frames; README has the measured table.
_BASE_CONFIG_: cfgs/kitti_models/second_iou.yaml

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

    ROI_HEAD:
        SHARED_FC: [128, 128]
        IOU_FC: [128, 128]
        NMS_CONFIG:
            TRAIN:
                NMS_PRE_MAXSIZE: 2048
                NMS_POST_MAXSIZE: 256
            TEST:
                NMS_PRE_MAXSIZE: 512
                NMS_POST_MAXSIZE: 100
        ROI_GRID_POOL:
            IN_CHANNEL: 256

OPTIMIZATION:
    BATCH_SIZE_PER_GPU: 2
    NUM_EPOCHS: 5
