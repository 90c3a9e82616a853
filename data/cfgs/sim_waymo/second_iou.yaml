# SECOND-IoU on a simulated waymo-like source (dataset_configs/sim_waymo_dataset.yaml: 360 degrees,
# +-51.2 m, x, y, z), sized for 2 CPU cores as sim/second_iou.yaml (its channels, heads and schedule)
# and the source model of the cross-sensor experiments (data/experiments/, docs/experiments.md).
# The anchor is the LSF / ST3D Waymo configs' [4.7, 2.1, 1.7] (simulated waymo-like cars average
# 4.80 x 2.11 x 1.79 m), its bottom on the simulated ground (the origin is the sensor, 2.2 m up).
#   lsf train --cfg data/cfgs/sim_waymo/second_iou.yaml --data ROOT
_BASE_CONFIG_: cfgs/sim/second_iou.yaml

DATA_CONFIG:
    _BASE_CONFIG_: cfgs/dataset_configs/sim_waymo_dataset.yaml

MODEL:
    DENSE_HEAD:
        ANCHOR_GENERATOR_CONFIG: [
            {
                'class_name': 'Car',
                'anchor_sizes': [[4.7, 2.1, 1.7]],
                'anchor_rotations': [0, 1.57],
                'anchor_bottom_heights': [-2.2],
                'align_center': False,
                'feature_map_stride': 8,
                'matched_threshold': 0.6,
                'unmatched_threshold': 0.45
            }
        ]
