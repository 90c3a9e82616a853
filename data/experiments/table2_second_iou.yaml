# LSF paper Table II (SECOND-IoU part) on simulated sensors: trained on a Waymo-like source, evaluated
# on the source (W) and on KITTI-like (->K) and nuScenes-like (->N) targets, AP_BEV / AP_3D, Avg.
# over the three; rows Source Only, ROS, PA-AUG, RBRS, Ours; Oracle rows (trained on the labelled target) give ST3D's Closed Gap. Full size: the
# frame counts and epochs of the sim/ configs' `make demo` recipe, 3 seeds.
#   lsf experiment --plan data/experiments/table2_second_iou.yaml --out output/experiments/table2_second_iou
# The evaluation settings per domain (ST3D's protocol: SHIFT_COOR, an overall 360-degree evaluation)
# are `lsf test --set` strings; the runner passes them on without interpreting them.
NAME: table2_second_iou
DESCRIPTION: "LSF Table II (SECOND-IoU): Waymo-like -> KITTI-like, nuScenes-like (simulated)"
CLASS: Car
SEEDS: 3
SOURCE: waymo
TARGETS: [nuscenes, kitti]
EVAL_SOURCE: true
BASELINE: source_only

DOMAINS:
  waymo:
    LABEL: Waymo-like
    PROFILE: waymo-like-urban
    FRAMES: 1600
    VAL_FRAMES: 200
    SEED: 21
    DIFFICULTY: reported
    EVAL_SET: ['DATA_CONFIG.FOV_POINTS_ONLY=False', 'DATA_CONFIG.EVAL_MODE=overall']
  nuscenes:
    LABEL: nuScenes-like
    PROFILE: nuscenes-like-urban
    FRAMES: 1600
    VAL_FRAMES: 200
    SEED: 22
    DIFFICULTY: reported
    # Mount 1.84 m vs the source's 2.2 m: target points lowered so the grounds meet (docs/eval.md).
    EVAL_SET: ['DATA_CONFIG.SHIFT_COOR=[0,0,-0.36]', 'DATA_CONFIG.FOV_POINTS_ONLY=False',
               'DATA_CONFIG.EVAL_MODE=overall']
    TRAIN_SET: ['DATA_CONFIG.SHIFT_COOR=[0,0,-0.36]']  # the Oracle, in the source's frame
  kitti:
    LABEL: KITTI-like
    PROFILE: kitti-like-urban
    FRAMES: 1600
    VAL_FRAMES: 200
    SEED: 23
    DIFFICULTY: reported
    # Mount 1.73 m vs 2.2 m; the camera-FOV crop and ST3D's FOV box filter, KITTI's moderate column.
    EVAL_SET: ['DATA_CONFIG.SHIFT_COOR=[0,0,-0.47]', 'DATA_CONFIG.FOV_POINTS_ONLY=True',
               'DATA_CONFIG.TEST.BOX_FILTER.FOV_FILTER=True', 'DATA_CONFIG.EVAL_MODE=kitti',
               'DATA_CONFIG.TEST.EVAL_IN_RANGE=False',
               'MODEL.DENSE_HEAD.ANCHOR_GENERATOR_CONFIG.0.anchor_sizes=[[4.2,2.0,1.6]]']
    # The Oracle trains on the labelled target in the source's frame (its ground moved to -2.2 m)
    # with the test-time anchor as its own, so the anchor setting above leaves it unchanged.
    TRAIN_SET: ['DATA_CONFIG.SHIFT_COOR=[0,0,-0.47]', 'DATA_CONFIG.FOV_POINTS_ONLY=True',
                'MODEL.DENSE_HEAD.ANCHOR_GENERATOR_CONFIG.0.anchor_sizes=[[4.2,2.0,1.6]]']

MODELS:
  - NAME: source_only
    LABEL: Source Only
    STAGES:
      - {NAME: train, CFG: cfgs/sim_waymo/second_iou.yaml}
  # The augmentation baselines of Table II (docs/configs.md "Baselines"), as Source Only on x, y, z.
  - NAME: ros
    LABEL: ROS
    STAGES:
      - {NAME: train, CFG: cfgs/sim_waymo/second_iou_ros.yaml}
  - NAME: pa_aug
    LABEL: PA-AUG
    STAGES:
      - {NAME: train, CFG: cfgs/sim_waymo/second_iou_pa_aug.yaml}
  - NAME: rbrs
    LABEL: RBRS
    STAGES:
      - {NAME: train, CFG: cfgs/sim_waymo/second_iou_rbrs.yaml}
  # DTS (Hu et al., CVPR 2023; docs/dts.md) adapts to the unlabelled training frames of one target,
  # so its stage needs the stage key TARGET_DATA (that domain's frames become
  # DATA_CONFIG_TAR.DATA_PATH, read with its EVAL_SET settings; docs/experiments.md) and a row is
  # adapted to one target. This table evaluates every row on both targets, so the row stays commented
  # out; a plan with the one target nuscenes (as table4_st3d.yaml) takes it as it is:
  # - NAME: dts
  #   LABEL: DTS
  #   STAGES:
  #     - {NAME: adapt, CFG: cfgs/sim_waymo/dts_second_iou.yaml, PRETRAINED: source_only, TARGET_DATA: nuscenes}
  - NAME: ours
    LABEL: Ours (LSF)
    STAGES:
      - {NAME: stage1, CFG: cfgs/sim_waymo/lsf_second_iou_stage1.yaml}
      - {NAME: stage2, CFG: cfgs/sim_waymo/lsf_second_iou_stage2.yaml, PRETRAINED: stage1, TEACHER: stage1}
  - NAME: oracle_nuscenes
    LABEL: Oracle
    ORACLE: nuscenes
    STAGES:
      - {NAME: train, CFG: cfgs/sim_waymo/second_iou.yaml}
  - NAME: oracle_kitti
    LABEL: Oracle
    ORACLE: kitti
    STAGES:
      - {NAME: train, CFG: cfgs/sim_waymo/second_iou.yaml}
