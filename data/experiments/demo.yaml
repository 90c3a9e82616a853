# The demo-sized cross-sensor experiment (docs/experiments.md): SECOND-IoU trained on a simulated
# Waymo-like source, evaluated on the source and on simulated KITTI-like and nuScenes-like targets
# (the -urban profiles), rows Source Only and Ours (LSF stage 1 from the Source Only checkpoint, then
# stage 2 with the stage-1 checkpoint as frozen teacher). Sized for under 20 minutes on 2 cores
# (measured: 718 s of CPU time, 36 min wall on a heavily loaded machine; docs/experiments.md). The
# evaluation settings are the cross-domain keys of docs/eval.md (SHIFT_COOR, EVAL_MODE, the FOV filter).
#   lsf experiment --plan data/experiments/demo.yaml --out output/experiments/demo
NAME: demo
DESCRIPTION: "Demo: Waymo-like -> KITTI-like / nuScenes-like (simulated), SECOND-IoU, demo-sized"
CLASS: Car
SEEDS: 1
SOURCE: waymo
TARGETS: [kitti, nuscenes]
EVAL_SOURCE: true
BASELINE: source_only

DOMAINS:
  waymo:
    LABEL: Waymo-like
    PROFILE: waymo-like-urban
    FRAMES: 600
    VAL_FRAMES: 60
    SEED: 11
    # The cross-domain evaluation settings (ST3D's protocol, docs/eval.md) as `lsf test --set` strings:
    # 360 degrees, one overall value (dummy 2-D boxes).
    DIFFICULTY: reported
    EVAL_SET: ['DATA_CONFIG.FOV_POINTS_ONLY=False', 'DATA_CONFIG.EVAL_MODE=overall']
  kitti:
    LABEL: KITTI-like
    PROFILE: kitti-like-urban
    FRAMES: 0
    VAL_FRAMES: 60
    SEED: 12
    DIFFICULTY: reported
    # Mount 1.73 m vs 2.2 m; the camera-FOV crop and ST3D's FOV box filter, KITTI's moderate column.
    EVAL_SET: ['DATA_CONFIG.SHIFT_COOR=[0,0,-0.47]', 'DATA_CONFIG.FOV_POINTS_ONLY=True',
               'DATA_CONFIG.TEST.BOX_FILTER.FOV_FILTER=True', 'DATA_CONFIG.EVAL_MODE=kitti']
  nuscenes:
    LABEL: nuScenes-like
    PROFILE: nuscenes-like-urban
    FRAMES: 0
    VAL_FRAMES: 60
    SEED: 13
    DIFFICULTY: reported
    # Mount 1.84 m vs the source's 2.2 m: target points lowered so the grounds meet (docs/eval.md).
    EVAL_SET: ['DATA_CONFIG.SHIFT_COOR=[0,0,-0.36]', 'DATA_CONFIG.FOV_POINTS_ONLY=False',
               'DATA_CONFIG.EVAL_MODE=overall']

MODELS:
  - NAME: source_only
    LABEL: Source Only
    STAGES:
      - {NAME: train, CFG: cfgs/sim/second_iou.yaml, EPOCHS: 3,
         SET: ['DATA_CONFIG.POINT_FEATURE_ENCODING.used_feature_list=x,y,z']}
  - NAME: ours
    LABEL: Ours (LSF)
    STAGES:
      - {NAME: stage1, CFG: cfgs/sim/lsf_second_iou_stage1.yaml, EPOCHS: 1, PRETRAINED: source_only}
      - {NAME: stage2, CFG: cfgs/sim/lsf_second_iou_stage2.yaml, EPOCHS: 1, PRETRAINED: stage1, TEACHER: stage1}
