# The domain-adaptation baselines at the cross-sensor demo's size (docs/self_training.md and
# docs/dts.md, "A measured run"): the demo's waymo-like source and its SECOND-IoU rows (Source Only,
# Ours = LSF stage 2 from it), then ST3D and DTS self-training on 400 unlabelled nuScenes-like
# frames, from Source Only (and ST3D from Ours: "Ours (w/ ST3D)", as Table IV). The simulated
# domains and training seeds are the demo's (data/experiments/demo.yaml), so its Source Only and
# Ours runs can be copied in; the nuScenes-like domain differs (400 training frames), so its
# validation frames do too.
#   lsf experiment --plan data/experiments/demo_uda.yaml --out output/experiments/demo_uda --seeds 3
NAME: demo_uda
DESCRIPTION: "Demo-sized domain adaptation: Waymo-like -> nuScenes-like (simulated), SECOND-IoU, ST3D and DTS"
CLASS: Car
SEEDS: 3
SOURCE: waymo
TARGETS: [nuscenes]
EVAL_SOURCE: false
BASELINE: source_only

DOMAINS:
  waymo:
    LABEL: Waymo-like
    PROFILE: waymo-like-urban
    FRAMES: 700
    VAL_FRAMES: 60
    SEED: 11
    # The model's own settings (sim_waymo_dataset.yaml): 360 degrees, one overall value (dummy 2-D
    # boxes), the objects inside +-51.2 m.
    DIFFICULTY: reported
  nuscenes:
    LABEL: nuScenes-like
    PROFILE: nuscenes-like-urban
    FRAMES: 400
    VAL_FRAMES: 60
    SEED: 13
    DIFFICULTY: reported
    # Mount 1.84 m vs the source's 2.2 m: target points lowered so the grounds meet (docs/eval.md).
    EVAL_SET: ['DATA_CONFIG.SHIFT_COOR=[0,0,-0.36]']
    TRAIN_SET: ['DATA_CONFIG.SHIFT_COOR=[0,0,-0.36]']

MODELS:
  - NAME: source_only
    LABEL: Source Only
    STAGES:
      - {NAME: train, CFG: cfgs/sim_waymo/second_iou.yaml, EPOCHS: 4}
  - NAME: ours
    LABEL: Ours (LSF)
    STAGES:
      - {NAME: stage2, CFG: cfgs/sim_waymo/lsf_second_iou_stage2.yaml, EPOCHS: 1, PRETRAINED: source_only,
         TEACHER: source_only, SET: ['LSF.TEACHER_INIT=source_only']}
  - NAME: st3d
    LABEL: ST3D
    STAGES:
      - {NAME: selftrain, CFG: cfgs/sim_waymo/st3d_second_iou.yaml, PRETRAINED: source_only, TARGET_DATA: nuscenes}
  - NAME: ours_st3d
    LABEL: Ours (w/ ST3D)
    STAGES:
      - {NAME: selftrain, CFG: cfgs/sim_waymo/st3d_second_iou.yaml, PRETRAINED: ours, TARGET_DATA: nuscenes}
  - NAME: dts
    LABEL: DTS
    STAGES:
      - {NAME: adapt, CFG: cfgs/sim_waymo/dts_second_iou.yaml, PRETRAINED: source_only, TARGET_DATA: nuscenes}
