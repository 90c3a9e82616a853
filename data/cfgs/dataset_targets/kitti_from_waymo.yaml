# The KITTI target of ST3D's / 3DOD-LSF's Waymo -> KITTI protocol, for `lsf test --target-cfg`
# (docs/eval.md, cross-domain evaluation): points and GT raised 1.6 m (Waymo's origin is near the
# ground), the camera-FOV crop, predictions whose centre leaves the image (5 px margin) dropped,
# the KITTI difficulties (Moderate reported). The test-time anchor of the reference is separate:
# --set "MODEL.DENSE_HEAD.ANCHOR_GENERATOR_CONFIG.0.anchor_sizes=[[4.2,2.0,1.6]]".
SHIFT_COOR: [0.0, 0.0, 1.6]
FOV_POINTS_ONLY: True
TEST:
    BOX_FILTER: {FOV_FILTER: True}
EVAL_MODE: kitti
