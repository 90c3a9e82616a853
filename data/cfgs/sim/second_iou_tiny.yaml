# The smallest SECOND-IoU that still has every stage, for tests and the overfit check: a
# 25.6 x 25.6 m window (BEV 32 x 32), 3-D channels 4-8-16-16-32, one layer per 2-D block of
# 32/64 channels, IoU head FC 64. It trades away nearly all capacity and range: it can memorise
# a few frames, not generalise; use sim/second_iou.yaml to train a usable detector.
_BASE_CONFIG_: cfgs/sim/second_iou.yaml

DATA_CONFIG:
    POINT_CLOUD_RANGE: [0, -12.8, -3, 25.6, 12.8, 1]

MODEL:
    BACKBONE_3D:
        NUM_FILTERS: [4, 8, 16, 16, 32]
    MAP_TO_BEV:
        NUM_BEV_FEATURES: 64
    BACKBONE_2D:
        LAYER_NUMS: [1, 1]
        NUM_FILTERS: [32, 64]
        NUM_UPSAMPLE_FILTERS: [64, 64]
    ROI_HEAD:
        SHARED_FC: [64, 64]
        IOU_FC: [64, 64]
        ROI_GRID_POOL:
            IN_CHANNEL: 128

OPTIMIZATION:
    BATCH_SIZE_PER_GPU: 1
