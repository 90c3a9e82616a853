# A kitti-like simulated target (data/sensors/kitti-like*.yaml, 1.73 m mount) for a model trained
# on waymo-like data (2.2 m mount), for `lsf test --target-cfg`: the simulator puts the origin at the
# sensor, so the target's ground is moved from -1.73 m to the source's -2.2 m (SHIFT_COOR z = -0.47);
# the camera-FOV crop, ST3D's FOV box filter and the KITTI difficulties (Moderate reported), as for
# a real KITTI target, every label counted (as the devkit). The settings of the cross-sensor demo's
# KITTI-like column, which adds the reference code's test-time anchor with --set (docs/eval.md).
SHIFT_COOR: [0.0, 0.0, -0.47]
FOV_POINTS_ONLY: True
TEST:
    BOX_FILTER: {FOV_FILTER: True}
    EVAL_IN_RANGE: False
EVAL_MODE: kitti
