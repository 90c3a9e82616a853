# Baseline PA-AUG, part-aware augmentation (Choi, Song, Kwak, IROS 2021), full size on Waymo:
# waymo/second_iou.yaml with PA-AUG-MD3D's `pa_aug` entry after the world augmentations at the
# public default setting (dropout 1 part p 0.2, swap p 0.2, mix p 0.2, sparse to 40 points p 0.1,
# noise 10 points p 0.1; Vehicle split into 8 parts). The paper does not state its Waymo setting;
# LR 0.003 as the other source pre-trainings of the reference code. docs/configs.md "Baselines".
_BASE_CONFIG_: cfgs/waymo/second_iou.yaml

DATA_CONFIG:
    DATA_AUGMENTOR:
        DISABLE_AUG_LIST: ['placeholder']
        AUG_CONFIG_LIST:
            - NAME: random_world_flip
              ALONG_AXIS_LIST: ['x', 'y']

            - NAME: random_world_rotation
              WORLD_ROT_ANGLE: [-0.78539816, 0.78539816]

            - NAME: random_world_scaling
              WORLD_SCALE_RANGE: [0.95, 1.05]

            - NAME: pa_aug
              EXP_NAME: 'dropout_p02_swap_p02_mix_p02_sparse40_p01_noise10_p01'

OPTIMIZATION:
    LR: 0.003
