#!/bin/bash
# Simulated 60 s sequences that follow real motion profiles (../shared/data), VIO in stereo and
# mono on each, ATE (SE3) as a share of the ground-truth path. Usage:
#   tools/sim_bench.sh [BUILD_DIR] [OUT_DIR]     (defaults: build/release, build/bench/sim)
# Sequences are simulated once and kept; delete OUT_DIR to re-render. RUN_FLAGS adds flags to
# every `dlvins run` (e.g. RUN_FLAGS=--sequential for load-independent, repeatable figures);
# MODES picks the modes (default "stereo mono"); SEED the simulator seed (default 1).
set -u
B=${1:-build/release}/dlvins
O=${2:-build/bench/sim}
S=../shared/data
mkdir -p "$O"
if [ ! -d "$S" ]; then echo "sim_bench: $S not found (the real motion profiles live there); skipping"; exit 0; fi
# shellcheck source=tools/sim_sequences.sh
. "$(dirname "$0")/sim_sequences.sh"
simulate_sequences "$B" "$O" "${SEED:-1}"
printf "%-16s %-6s %9s %8s %8s %7s %6s %7s\n" sequence mode ATE_m path_m ATE_% resets fps init_s
for entry in "${SIM_SEQUENCES[@]}"; do
  name=${entry%%|*}
  seq="$O/$name"
  [ -d "$seq/mav0" ] || continue
  for mode in ${MODES:-stereo mono}; do
    out="$O/run_${name}_$mode"
    # shellcheck disable=SC2086
    "$B" run --dataset "$seq" --mode "$mode" --out "$out" ${RUN_FLAGS:-} > "$out.log" 2>&1 || { echo "$name $mode: run failed, see $out.log"; continue; }
    "$B" eval ate --keep-exit-zero --gt "$seq/mav0/state_groundtruth_estimate0/data.csv" --est "$out/odometry.tum" --json "$out/ate.json" > /dev/null 2>&1
    python3 - "$out" "$name" "$mode" <<'PY'
import json, sys
out, name, mode = sys.argv[1:4]
a = json.load(open(out + "/ate.json")); s = json.load(open(out + "/summary.json"))
print("%-16s %-6s %9.4f %8.1f %7.3f%% %6d %6.1f %7.2f" % (name, mode, a["rmse"], a["gt_length_m"],
      100 * a["rmse"] / a["gt_length_m"], s["failures"], s["fps"], s["init_time_s"]))
PY
  done
done
