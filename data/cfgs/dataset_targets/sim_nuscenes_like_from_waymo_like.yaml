# A nuscenes-like simulated target (data/sensors/nuscenes-like*.yaml, 1.84 m mount) for a model
# trained on waymo-like data (2.2 m mount), for `lsf test --target-cfg`: ground moved from -1.84 m to
# -2.2 m (SHIFT_COOR z = -0.36), all 360 degrees, one overall value (dummy 2-D boxes; docs/eval.md),
# the objects inside the model's range (a sim_waymo model's +-51.2 m; the simulator labels to 60 m).
# The settings of the cross-sensor demo's nuScenes-like column (data/experiments/demo.yaml).
SHIFT_COOR: [0.0, 0.0, -0.36]
FOV_POINTS_ONLY: False
EVAL_MODE: overall
TEST:
    EVAL_IN_RANGE: True
