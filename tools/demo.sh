#!/usr/bin/env bash
# The main job (`make demo`): simulate a kitti-like dataset (1,600 + 100 frames) and its
# gt_sampling database, train a sim/ SECOND-IoU on it (5 epochs, validation AP after each), test it
# on the simulated validation split, print the KITTI AP table and save BEV pictures (ground truth
# green, detections red) of a few validation frames. Sized for under 30 minutes on 2 cores; every
# step draws a progress bar.
# usage: tools/demo.sh [LSF_BINARY] [OUT_DIR]; env: DEMO_TRAIN_FRAMES, DEMO_VAL_FRAMES, DEMO_EPOCHS,
#        DEMO_CFG (default data/cfgs/sim/second_iou.yaml), LSF_NUM_THREADS.
set -euo pipefail
LSF=${1:-build/bin/lsf}
OUT=${2:-output/demo}
HERE=$(cd "$(dirname "$0")/.." && pwd)
CFG=${DEMO_CFG:-$HERE/data/cfgs/sim/second_iou.yaml}
TRAIN_FRAMES=${DEMO_TRAIN_FRAMES:-1600}
VAL_FRAMES=${DEMO_VAL_FRAMES:-100}
EPOCHS=${DEMO_EPOCHS:-5}
# Worker threads sleep instead of spinning while they wait: on a shared or busy machine spinning
# threads make every small parallel region wait for descheduled spinners (docs/training.md).
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}

"$LSF" --version
DATA=$OUT/sim_kitti_${TRAIN_FRAMES}_${VAL_FRAMES}  # named by its size: other sizes never reuse it
RUN=$OUT/run_${TRAIN_FRAMES}x${EPOCHS}
start=$(date +%s)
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
CKPT=$(ls -1 "$RUN"/ckpt/checkpoint_epoch_*.lsf | grep -v _iter_ | sed 's/.*_\([0-9]*\)\.lsf/\1 &/' | sort -n | tail -1 | cut -d' ' -f2)
"$LSF" test --ckpt "$CKPT" --data "$DATA" --split val --out "$OUT/test" --render 4

end=$(date +%s)
echo
echo "demo finished in $(( (end - start) / 60 )) min $(( (end - start) % 60 )) s:"
echo "  AP table          $OUT/test/result.txt (JSON: $OUT/test/eval.json)"
echo "  result files      $OUT/test/final_result/data/"
echo "  BEV pictures      $OUT/test/bev/*.png (ground truth green, detections red)"
echo "  training metrics  $RUN/metrics.csv, validation AP per epoch $RUN/eval_metrics.csv, checkpoints $RUN/ckpt/"
