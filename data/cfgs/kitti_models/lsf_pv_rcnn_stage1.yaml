# LSF stage 1 with PV-RCNN on KITTI (docs/lsf.md; 3DOD-LSF tools/cfgs/kitti_models/pv_rcnn_car.yaml):
# OpenPCDet's PV-RCNN, Car only, trained on the CBS-selected copy among 64, 32, 32^, 16, 16^ (beams
# labelled by scan order of the raw velodyne files) with L_det alone; x, y, z only, no gt_sampling,
# 80 epochs at LR 0.01, weight decay 0.01, as the reference's KITTI PV-RCNN config.
_BASE_CONFIG_: cfgs/kitti_models/pv_rcnn.yaml

CLASS_NAMES: ['Car']

DATA_CONFIG:
    DATA_AUGMENTOR:
        DISABLE_AUG_LIST: ['gt_sampling']

    POINT_FEATURE_ENCODING: {
        encoding_type: absolute_coordinates_encoding,
        used_feature_list: ['x', 'y', 'z'],
        src_feature_list: ['x', 'y', 'z', 'intensity'],
    }

MODEL:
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

LSF:
    CANDIDATES: ['64', '32', '32^', '16', '16^']
    BEAM_LABEL: auto
    CANDIDATE_GT: recount
    SELECTION: confidence
    FCA: {WEIGHT: 0.0}
    GERA: {WEIGHT: 0.0}
