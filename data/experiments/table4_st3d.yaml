# LSF paper Table IV: Waymo-like -> nuScenes-like with a domain-adaptation method (ST3D), AP_BEV /
# AP_3D and ST3D's Closed Gap against the Oracle (trained on the labelled target).
#   lsf experiment --plan data/experiments/table4_st3d.yaml --out output/experiments/table4_st3d
# The "ST3D" and "Ours (w/ ST3D)" rows self-train (cfgs/sim_waymo/st3d_second_iou.yaml) on the target's
# unlabelled training frames, from the Source Only and the LSF stage-2 checkpoints.
NAME: table4_st3d
DESCRIPTION: "LSF Table IV: Waymo-like -> nuScenes-like, with domain adaptation (simulated)"
CLASS: Car
SEEDS: 3
SOURCE: waymo
TARGETS: [nuscenes]
BASELINE: source_only

DOMAINS:
  waymo:
    LABEL: Waymo-like
    PROFILE: waymo-like-urban
    FRAMES: 1600
    VAL_FRAMES: 200
    SEED: 21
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

MODELS:
  - NAME: source_only
    LABEL: Source only
    STAGES:
      - {NAME: train, CFG: cfgs/sim_waymo/second_iou.yaml}
  - NAME: ours
    LABEL: Ours
    STAGES:
      - {NAME: stage1, CFG: cfgs/sim_waymo/lsf_second_iou_stage1.yaml}
      - {NAME: stage2, CFG: cfgs/sim_waymo/lsf_second_iou_stage2.yaml, PRETRAINED: stage1, TEACHER: stage1}
  # ST3D self-training (docs/self_training.md) on the unlabelled nuScenes-like training frames,
  # read with the target's EVAL_SET settings (TARGET_DATA), from the Source Only and the LSF models.
  - NAME: st3d
    LABEL: ST3D
    STAGES:
      - {NAME: selftrain, CFG: cfgs/sim_waymo/st3d_second_iou.yaml, PRETRAINED: source_only, TARGET_DATA: nuscenes}
  - NAME: ours_st3d
    LABEL: Ours (w/ ST3D)
    STAGES:
      - {NAME: selftrain, CFG: cfgs/sim_waymo/st3d_second_iou.yaml, PRETRAINED: ours, TARGET_DATA: nuscenes}
  - NAME: oracle
    LABEL: Oracle
    ORACLE: nuscenes
    STAGES:
      - {NAME: train, CFG: cfgs/sim_waymo/second_iou.yaml}
