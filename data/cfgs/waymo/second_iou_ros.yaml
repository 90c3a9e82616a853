# Baseline ROS, random object scaling (ST3D), full size on Waymo: the LSF reference code's ROS
# baseline (3DOD-LSF waymo_general/pretrained/secondiou_ROS.yaml with da_waymo_general_ROS.yaml):
# waymo/second_iou.yaml with each Vehicle and its points scaled by s ~ U(0.75, 1.05) about its
# bottom centre, then world flip x / y, rotation +-pi/4, scaling [0.95, 1.05]; 30 epochs at LR 0.003.
# docs/configs.md "Baselines".
_BASE_CONFIG_: cfgs/waymo/second_iou.yaml

DATA_CONFIG:
    DATA_AUGMENTOR:
        DISABLE_AUG_LIST: ['placeholder']
        AUG_CONFIG_LIST:
            - NAME: random_object_scaling
              SCALE_UNIFORM_NOISE: [0.75, 1.05]

            - NAME: random_world_flip
              ALONG_AXIS_LIST: ['x', 'y']

            - NAME: random_world_rotation
              WORLD_ROT_ANGLE: [-0.78539816, 0.78539816]

            - NAME: random_world_scaling
              WORLD_SCALE_RANGE: [0.95, 1.05]

OPTIMIZATION:
    LR: 0.003
