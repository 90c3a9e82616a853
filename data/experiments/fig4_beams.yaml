# LSF paper Fig. 4, single-dataset generalisation: SECOND-IoU trained on 64-beam KITTI-like data,
# evaluated on its validation set and on beam-downsampled copies of it (`lsf downsample`): 64, 32,
# 32^ (32 beams, every 2nd point per beam), 16, 16^. Rows Source Only and Ours (LSF trained on the
# same 64-beam data). DIR/fig4.png plots AP_3D against the beam count.
#   lsf experiment --plan data/experiments/fig4_beams.yaml --out output/experiments/fig4_beams
NAME: fig4_beams
DESCRIPTION: "LSF Fig. 4: KITTI-like 64-beam training, validation at 64 / 32 / 32^ / 16 / 16^ beams (simulated)"
CLASS: Car
SEEDS: 1
SOURCE: kitti
TARGETS: [kitti]
BASELINE: source_only

DOMAINS:
  kitti:
    LABEL: KITTI-like
    PROFILE: kitti-like-urban
    FRAMES: 1600
    VAL_FRAMES: 200
    SEED: 31
    DIFFICULTY: moderate
    BEAMS: '64'
    VARIANTS: ['32', '32^', '16', '16^']

MODELS:
  - NAME: source_only
    LABEL: Source Only
    STAGES:
      - {NAME: train, CFG: cfgs/sim/second_iou.yaml, SET: ['DATA_CONFIG.POINT_FEATURE_ENCODING.used_feature_list=x,y,z']}
  - NAME: ours
    LABEL: Ours (LSF)
    STAGES:
      - {NAME: stage1, CFG: cfgs/sim/lsf_second_iou_stage1.yaml, PRETRAINED: source_only}
      - {NAME: stage2, CFG: cfgs/sim/lsf_second_iou_stage2.yaml, PRETRAINED: stage1, TEACHER: stage1}
