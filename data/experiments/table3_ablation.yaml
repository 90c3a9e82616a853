# LSF paper Table III, the ablation (SECOND-IoU, Waymo-like source): AP_3D on W, ->N, ->K and Avg.
# for the components BDS (beam-based downsampling), CBS (confidence-based selection), FCA and GERA.
#   none          Source Only
#   BDS           LSF stage 1 with random candidate selection (cfgs/sim_waymo/lsf_second_iou_bds.yaml)
#   BDS+CBS       LSF stage 1 (confidence-based selection, L_det only; lsf_second_iou_bds_cbs.yaml)
#   +FCA / +GERA  stage 2 with only one alignment loss (lsf_second_iou_fca.yaml / _gera.yaml)
#   all           stage 2 as published (FCA 1, GERA 5)
#   lsf experiment --plan data/experiments/table3_ablation.yaml --out output/experiments/table3_ablation
NAME: table3_ablation
DESCRIPTION: "LSF Table III: ablation of BDS, CBS, FCA, GERA (SECOND-IoU, Waymo-like source, simulated)"
CLASS: Car
SEEDS: 3
SOURCE: waymo
TARGETS: [nuscenes, kitti]
EVAL_SOURCE: true
BASELINE: none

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
    FRAMES: 0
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
    FRAMES: 0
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
  - NAME: none
    LABEL: none
    STAGES:
      - {NAME: train, CFG: cfgs/sim_waymo/second_iou.yaml}
  - NAME: bds
    LABEL: BDS
    STAGES:
      - {NAME: stage1, CFG: cfgs/sim_waymo/lsf_second_iou_bds.yaml, PRETRAINED: none}
  - NAME: bds_cbs
    LABEL: BDS+CBS
    STAGES:
      - {NAME: stage1, CFG: cfgs/sim_waymo/lsf_second_iou_bds_cbs.yaml, PRETRAINED: none}
  - NAME: fca
    LABEL: BDS+CBS+FCA
    STAGES:
      - {NAME: stage2, CFG: cfgs/sim_waymo/lsf_second_iou_fca.yaml, PRETRAINED: bds_cbs, TEACHER: bds_cbs}
  - NAME: gera
    LABEL: BDS+CBS+GERA
    STAGES:
      - {NAME: stage2, CFG: cfgs/sim_waymo/lsf_second_iou_gera.yaml, PRETRAINED: bds_cbs, TEACHER: bds_cbs}
  - NAME: all
    LABEL: all (Ours)
    STAGES:
      - {NAME: stage2, CFG: cfgs/sim_waymo/lsf_second_iou_stage2.yaml, PRETRAINED: bds_cbs, TEACHER: bds_cbs}
