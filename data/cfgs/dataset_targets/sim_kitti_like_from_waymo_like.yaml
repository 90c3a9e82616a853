# A kitti-like simulated target (data/sensors/kitti-like*.yaml, 1.73 m mount) for a model trained
# on waymo-like data (2.2 m mount), for `lsf test --target-cfg`: the simulator puts the origin at the
# sensor, so the target's ground is moved from -1.73 m to the source's -2.2 m (SHIFT_COOR z = -0.47);
# the camera-FOV crop, ST3D's FOV box filter and the KITTI difficulties (Moderate reported), as for
# a real KITTI target. The shift follows from the mount heights; no AP has been measured with it yet.
SHIFT_COOR: [0.0, 0.0, -0.47]
FOV_POINTS_ONLY: True
TEST:
    BOX_FILTER: {FOV_FILTER: True}
EVAL_MODE: kitti
