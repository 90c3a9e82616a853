# The nuScenes target of the Waymo -> nuScenes protocol (ST3D, 3DOD-LSF), for `lsf test
# --target-cfg` on nuScenes data converted to KITTI format: points and GT raised 1.8 m, all
# 360 degrees, one overall value (dummy 2-D boxes; docs/eval.md, cross-domain evaluation).
SHIFT_COOR: [0.0, 0.0, 1.8]
FOV_POINTS_ONLY: False
EVAL_MODE: overall
