# LSF paper Table II (PV-RCNN part) on simulated sensors, the counterpart of table2_second_iou.yaml:
# trained on a Waymo-like source, evaluated on the source (W) and on KITTI-like (->K) and
# nuScenes-like (->N) targets, AP_BEV / AP_3D, Avg. over the three; rows Source Only and Ours (the
# paper's two PV-RCNN rows), and an Oracle row per target (trained on the labelled target) for ST3D's
# Closed Gap, all with sim/pv_rcnn.yaml. Its own plan, so that Closed Gap starts from PV-RCNN's
# Source Only and ends at PV-RCNN's Oracles. The domains are table2_second_iou.yaml's (same
# simulation seeds, so the two plans see the same frames). 3 seeds.
#   lsf experiment --plan data/experiments/table2_pv_rcnn.yaml --out output/experiments/table2_pv_rcnn
NAME: table2_pv_rcnn
DESCRIPTION: "LSF Table II (PV-RCNN): Waymo-like -> KITTI-like, nuScenes-like (simulated)"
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
      - {NAME: train, CFG: cfgs/sim_waymo/pv_rcnn.yaml}
  - NAME: ours
    LABEL: Ours (LSF)
    STAGES:
      - {NAME: stage1, CFG: cfgs/sim_waymo/lsf_pv_rcnn_stage1.yaml}
      - {NAME: stage2, CFG: cfgs/sim_waymo/lsf_pv_rcnn_stage2.yaml, PRETRAINED: stage1, TEACHER: stage1}
  - NAME: oracle_nuscenes
    LABEL: Oracle
    ORACLE: nuscenes
    STAGES:
      - {NAME: train, CFG: cfgs/sim_waymo/pv_rcnn.yaml}
  - NAME: oracle_kitti
    LABEL: Oracle
    ORACLE: kitti
    STAGES:
      - {NAME: train, CFG: cfgs/sim_waymo/pv_rcnn.yaml}
