# The demo-sized cross-sensor experiment (`make demo`, docs/experiments.md): SECOND-IoU trained on a
# simulated Waymo-like source (360 degrees, +-51.2 m: data/cfgs/sim_waymo/), evaluated on the source
# and on simulated KITTI-like and nuScenes-like targets (the -urban profiles). Rows: Source Only and
# Ours (LSF stage 2 started from the Source Only checkpoint, teacher = Source Only: the warm start of
# docs/lsf.md). The evaluation settings are the cross-domain keys of docs/eval.md.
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
    FRAMES: 700
    VAL_FRAMES: 60
    SEED: 11
    # The model's own settings (sim_waymo_dataset.yaml): 360 degrees, one overall value (dummy 2-D
    # boxes), the objects inside +-51.2 m.
    DIFFICULTY: reported
    VARIANTS: ['32', '32^', '16', '16^']  # beam-downsampled copies (Fig. 4: AP against beam count)
  kitti:
    LABEL: KITTI-like
    PROFILE: kitti-like-urban
    FRAMES: 0
    VAL_FRAMES: 60
    SEED: 12
    DIFFICULTY: reported
    # Mount 1.73 m vs 2.2 m (SHIFT_COOR), the camera-FOV crop, ST3D's FOV box filter, KITTI's
    # moderate column over every labelled car (as the devkit), and the reference code's test-time
    # anchor [4.2, 2.0, 1.6] (trained with [4.7, 2.1, 1.7]; docs/eval.md "anchor").
    EVAL_SET: ['DATA_CONFIG.SHIFT_COOR=[0,0,-0.47]', 'DATA_CONFIG.FOV_POINTS_ONLY=True',
               'DATA_CONFIG.TEST.BOX_FILTER.FOV_FILTER=True', 'DATA_CONFIG.EVAL_MODE=kitti',
               'DATA_CONFIG.TEST.EVAL_IN_RANGE=False',
               'MODEL.DENSE_HEAD.ANCHOR_GENERATOR_CONFIG.0.anchor_sizes=[[4.2,2.0,1.6]]']
  nuscenes:
    LABEL: nuScenes-like
    PROFILE: nuscenes-like-urban
    FRAMES: 0
    VAL_FRAMES: 60
    SEED: 13
    DIFFICULTY: reported
    # Mount 1.84 m vs the source's 2.2 m: target points lowered so the grounds meet (docs/eval.md).
    EVAL_SET: ['DATA_CONFIG.SHIFT_COOR=[0,0,-0.36]']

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
