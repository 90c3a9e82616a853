# Baseline SN, statistical normalisation ("Train in Germany, Test in the USA"; ST3D
# normalize_object_size), full size on Waymo: 3DOD-LSF waymo_general/secondiou/secondiou_SN.yaml with
# da_waymo_general_SN.yaml. Every Vehicle resized by SIZE_RES = target mean - source mean, here
# Waymo -> KITTI [-0.91, -0.49, -0.26] (Waymo -> nuScenes: [-0.16, -0.15, -0.06]), its points
# scaled with it about the bottom centre; then the world augmentations; 30 epochs at LR 0.003.
# SN is weakly supervised (it reads target statistics): one model per target. docs/configs.md.
_BASE_CONFIG_: cfgs/waymo/second_iou.yaml

DATA_CONFIG:
    DATA_AUGMENTOR:
        DISABLE_AUG_LIST: ['placeholder']
        AUG_CONFIG_LIST:
            - NAME: normalize_object_size
              SIZE_RES: [-0.91, -0.49, -0.26]

            - NAME: random_world_flip
              ALONG_AXIS_LIST: ['x', 'y']

            - NAME: random_world_rotation
              WORLD_ROT_ANGLE: [-0.78539816, 0.78539816]

            - NAME: random_world_scaling
              WORLD_SCALE_RANGE: [0.95, 1.05]

OPTIMIZATION:
    LR: 0.003
