# PV-RCNN on the simulated waymo-like source (dataset_configs/sim_waymo_dataset.yaml: 360 degrees,
# +-51.2 m, x, y, z), sized for 2 CPU cores as sim/pv_rcnn.yaml (its channels, keypoints and heads),
# with the Waymo anchor of sim_waymo/second_iou.yaml. The source model of the PV-RCNN half of the
# cross-sensor Table II (data/experiments/table2_pv_rcnn.yaml).
#   lsf train --cfg data/cfgs/sim_waymo/pv_rcnn.yaml --data ROOT
_BASE_CONFIG_: cfgs/sim/pv_rcnn.yaml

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

OPTIMIZATION:
    # The table plans' budget. Not yet checked here: on the kitti-like single-domain data
    # sim/pv_rcnn.yaml passes 80 3D AP only from epoch 6 of its 9.
    NUM_EPOCHS: 5
