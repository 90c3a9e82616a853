# LSF ablation "BDS + CBS" (LSF paper Table "Ablation study", row 3; docs/lsf.md), demo-sized:
# beam-based downsampling with confidence-based selection, L_det alone. This is stage 1 as it is
# (lsf_second_iou_stage1.yaml); the file exists so an experiment plan can name each row.
_BASE_CONFIG_: cfgs/sim_waymo/lsf_second_iou_stage1.yaml
