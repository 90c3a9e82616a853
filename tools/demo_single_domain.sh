#!/usr/bin/env bash
# The single-domain demo (`make demo-single`): simulate a kitti-like dataset (1,600 + 100 frames) and
# its gt_sampling database, train a sim/ SECOND-IoU on it (5 epochs, validation AP after each), test
# it on the simulated validation split, print the KITTI AP table and save BEV pictures (ground truth
# green, detections red) of a few validation frames. Sized for under 30 minutes on 2 cores; every
# step draws a progress bar. Re-running resumes.
# usage: tools/demo_single_domain.sh [LSF_BINARY] [OUT_DIR]; env: DEMO_TRAIN_FRAMES, DEMO_VAL_FRAMES,
#        DEMO_EPOCHS, DEMO_CFG (default data/cfgs/sim/second_iou.yaml), LSF_NUM_THREADS.
DEMO_DEFAULT_OUT=output/demo_single
source "$(dirname "$0")/demo_env.sh"
CFG=${DEMO_CFG:-$HERE/data/cfgs/sim/second_iou.yaml}
TRAIN_FRAMES=${DEMO_TRAIN_FRAMES:-1600}
VAL_FRAMES=${DEMO_VAL_FRAMES:-100}
EPOCHS=${DEMO_EPOCHS:-5}

DATA=$OUT/sim_kitti_${TRAIN_FRAMES}_${VAL_FRAMES}  # named by its size: other sizes never reuse it
RUN=$OUT/run_$(basename "$CFG" .yaml)_${TRAIN_FRAMES}x${EPOCHS}
echo "== 1/3 simulate: $TRAIN_FRAMES train + $VAL_FRAMES val kitti-like frames -> $DATA"
if [ ! -f "$DATA/ImageSets/val.txt" ]; then
    "$LSF" simulate --profile kitti-like --frames "$TRAIN_FRAMES" --val-frames "$VAL_FRAMES" --seed 2024 --out "$DATA"
else
    echo "   (already there)"
fi
if [ ! -f "$DATA/lsf_gt_database_train.bin" ]; then  # the gt_sampling database of the training split
    "$LSF" gt-database "$DATA"
fi

echo "== 2/3 train: $(basename "$CFG"), $EPOCHS epochs -> $RUN (log: $RUN/train.log)"
"$LSF" train --cfg "$CFG" --data "$DATA" --out "$RUN" --epochs "$EPOCHS" --resume --ckpt-keep 2 \
    --eval-every 1 --eval-split val  # validation AP after every epoch: $RUN/eval_metrics.csv

echo "== 3/3 test on the simulated validation split (AP table, BEV pictures of 4 frames)"
CKPT="$RUN/ckpt/checkpoint_epoch_$EPOCHS.lsf"
"$LSF" test --ckpt "$CKPT" --data "$DATA" --split val --out "$OUT/test" --render 4

echo
demo_finished
echo "  AP table          $OUT/test/result.txt (JSON: $OUT/test/eval.json)"
echo "  result files      $OUT/test/final_result/data/"
echo "  BEV pictures      $OUT/test/bev/*.png (ground truth green, detections red)"
echo "  training metrics  $RUN/metrics.csv, validation AP per epoch $RUN/eval_metrics.csv, checkpoints $RUN/ckpt/"
