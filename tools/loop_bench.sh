#!/usr/bin/env bash
# Loop closure on simulated sequences that revisit places: odometry vs loop-closed ATE (online,
# loop.tum, and by the final pose graph, loop_final.tum), true and
# false loops (dlvins eval loops checks every verified edge against ground truth), per path (bow,
# anyloc) and mode (stereo, mono), and odometry frames/s (threaded) with and without a loop closer.
# Usage: tools/loop_bench.sh BUILD_DIR OUT_DIR [DURATION_S]
#   DURATION_S of the `loop` preset (default 64: 2 s at rest, then 3 laps of a 3 m circle).
# anyloc runs with a SEEDED RANDOM DINOv2 ViT-S/14 (tools/fixtures/seeded_dinov2.py, needs Debian's
# python3-torch) unless models/dinov2/dinov2_vits14_pretrain.pth (the official file) is present,
# and VLAD centres fitted by `dlvins vocab train --vlad` on images that are not evaluated (the
# simulator's hall world, seed 1234, as the default BoW vocabulary).
set -euo pipefail
BUILD=${1:?build dir}
OUT=${2:?output dir}
DURATION=${3:-64}
DL=$BUILD/dlvins
mkdir -p "$OUT"
SEQ=$OUT/sim_loop_${DURATION}s
[ -d "$SEQ/mav0" ] || "$DL" simulate --preset loop --duration "$DURATION" --seed 11 --out "$SEQ" > /dev/null
GT=$SEQ/mav0/state_groundtruth_estimate0/data.csv

PATHS="bow"
DINO=models/dinov2/dinov2_vits14_pretrain.pth
if [ ! -f "$DINO" ]; then
  DINO=$OUT/dinov2_vits14_seeded.pth
  if [ ! -f "$DINO" ] && /usr/bin/python3 -c "import torch" 2> /dev/null; then
    /usr/bin/python3 tools/fixtures/seeded_dinov2.py "$DINO"
  fi
fi
if [ -f "$DINO" ]; then
  TRAIN=$OUT/vlad_train
  [ -d "$TRAIN/mav0" ] || "$DL" simulate --world hall --seed 1234 --preset aerial_fast --mono --duration 30 --out "$TRAIN" > /dev/null
  VLAD=$OUT/vits14_l10_value_c32.vlad
  [ -f "$VLAD" ] || "$DL" vocab train --vlad --images "$TRAIN/mav0/cam0/data" --every 5 --dinov2 "$DINO" --out "$VLAD"
  PATHS="bow anyloc"
else
  echo "== anyloc skipped: no DINOv2 checkpoint and no python3-torch to make a seeded one"
fi

ate() { "$DL" eval ate --keep-exit-zero --gt "$GT" --est "$1" | sed -E 's/ \| mean.*\| gt path/ | gt path/'; }
for mode in stereo mono; do
  for path in $PATHS; do
    run=$OUT/run_${path}_${mode}
    extra=()
    [ "$path" = anyloc ] && extra=(--set "loop.dinov2=$DINO" --set "loop.vlad=$VLAD")
    "$DL" run --dataset "$SEQ" --mode "$mode" --sequential --loop "$path" "${extra[@]}" --out "$run" | tail -1
    echo "== $path $mode: odometry  $(ate "$run/odometry.tum")"
    echo "== $path $mode: loop      $(ate "$run/loop.tum")"
    echo "== $path $mode: final     $(ate "$run/loop_final.tum")"
    "$DL" eval loops --gt "$GT" --loops "$run/loops.csv" --json "$run/loops_eval.json"
    /usr/bin/python3 -c "import json,sys; d=json.load(open(sys.argv[1])); t=d['timing_ms']; \
print('   loop stages [ms mean / p95]:', ', '.join(f'{k} {v[\"mean\"]:.1f}/{v[\"p95\"]:.1f}' for k,v in sorted(t.items()) if k.startswith('loop')))" "$run/summary.json"
  done
done
echo "== odometry frames/s, threaded (stereo): none vs bow"
for path in none bow; do
  "$DL" run --dataset "$SEQ" --loop "$path" --out "$OUT/fps_$path" | tail -1
done
