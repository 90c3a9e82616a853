#!/usr/bin/env bash
# The main job (`make demo`): the cross-sensor experiment at demo size (data/experiments/demo.yaml,
# docs/experiments.md). Simulates a waymo-like source (700 + 60 frames) and kitti-like and
# nuscenes-like targets (60 validation frames each, the kitti-like one also at 32, 32^, 16 and 16^
# beams), trains a 2-core SECOND-IoU on the source (Source Only) and the LSF method on top of it
# (Ours), evaluates both on every domain with the cross-domain protocol, prints the table, draws the
# AP-against-beams plot (Fig. 4) and the per-domain bars, and saves BEV pictures of a few target
# frames with both models' boxes (left Source Only, right Ours; ground truth green, detections red).
# Sized for about 30 minutes on 2 cores; every step draws a progress bar. Re-running resumes.
# usage: tools/demo.sh [LSF_BINARY] [OUT_DIR]; env: DEMO_PLAN (default data/experiments/demo.yaml),
#        DEMO_SEEDS (default: the plan's), LSF_NUM_THREADS.
DEMO_DEFAULT_OUT=output/demo
source "$(dirname "$0")/demo_env.sh"
PLAN=${DEMO_PLAN:-$HERE/data/experiments/demo.yaml}

echo "== 1/2 the experiment: $PLAN -> $OUT (simulate, train Source Only and Ours, evaluate on every domain)"
"$LSF" experiment --plan "$PLAN" --out "$OUT" ${DEMO_SEEDS:+--seeds "$DEMO_SEEDS"}

echo "== 2/2 BEV pictures of target frames: left Source Only, right Ours (ground truth green, detections red)"
mkdir -p "$OUT/bev"
for dom in kitti nuscenes; do
    ids=$(head -n 2 "$OUT/data/$dom/ImageSets/val.txt")
    for id in $ids; do
        "$LSF" render --points "$OUT/data/$dom/training/velodyne/$id.bin" \
            --labels "$OUT/data/$dom/training/label_2/$id.txt" --calib "$OUT/data/$dom/training/calib/$id.txt" \
            --results "$OUT/eval/source_only/seed0/$dom/final_result/data/$id.txt" \
            --results "$OUT/eval/ours/seed0/$dom/final_result/data/$id.txt" \
            --range -51.2,-51.2,-4.2,51.2,51.2,1.8 --min-score 0.3 --out "$OUT/bev/${dom}_$id.png"
    done
done

echo
cat "$OUT/tables.md"
echo
demo_finished
echo "  tables            $OUT/tables.md (JSON: $OUT/tables.json)"
echo "  plots             $OUT/fig4.png (AP_3D against beams), $OUT/bars.png (AP_3D per domain)"
echo "  BEV pictures      $OUT/bev/*.png (left Source Only, right Ours)"
echo "  runs and logs     $OUT/runs/, $OUT/eval/, $OUT/logs/"
