# A nuscenes-like simulated target (data/sensors/nuscenes-like*.yaml, 1.84 m mount) for a model
# trained on waymo-like data (2.2 m mount), for `lsf test --target-cfg`: ground moved from -1.84 m to
# -2.2 m (SHIFT_COOR z = -0.36), all 360 degrees, one overall value (dummy 2-D boxes; docs/eval.md).
# The shift follows from the mount heights; no AP has been measured with it yet.
SHIFT_COOR: [0.0, 0.0, -0.36]
FOV_POINTS_ONLY: False
EVAL_MODE: overall
