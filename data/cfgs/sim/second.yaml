# SECOND (one stage) sized for 2 CPU cores on simulated kitti-like data: the trade-offs of
# sim/second_iou.yaml (51.2 m range, 0.1 m voxels, 8-16-32-32-64 / 64-128 channels, Car only,
# gt_sampling Car:15, camera-FOV crop, 5 epochs at batch 2 on 1,600 frames), without the IoU head: boxes are scored by
# the classification branch, which ranks localisation quality worse than a predicted IoU.
_BASE_CONFIG_: cfgs/kitti_models/second.yaml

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

OPTIMIZATION:
    BATCH_SIZE_PER_GPU: 2
    NUM_EPOCHS: 5
