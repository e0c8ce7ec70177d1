#!/bin/bash
# `make paper`: the sweeps behind the paper's tables and figures, in one go. Simulates the six
# sequences once (build/bench/sim), runs configs/sweeps/paper.yaml, paper_loop.yaml (BoW loop
# closure) and paper_keypoint_cap.yaml (each its own database: resumable, run again to continue),
# then writes the tables (markdown, LaTeX, CSV) and the figures. Usage:
#   tools/paper.sh [BUILD_DIR] [OUT_DIR]     (defaults: build/release, build/paper)
# Environment: PAPER_JOBS (runs at once, default 1: figures of runs that share 2 cores are not
# timings), PAPER_DATASETS (a datasets file added to both sweeps), PAPER_FLAGS (more `bench sweep`
# flags, e.g. "--repeats 1 --frontends gftt_lk,xfeat_lk" for a first pass; the full sweep later
# resumes from its rows), PAPER_ENGINE (local | slurm).
set -euo pipefail
cd "$(dirname "$0")/.."  # the repository root: the paths below are relative to it
B=${1:-build/release}/dlvins
O=${2:-build/paper}
S=../shared/data
if [ ! -d "$S" ]; then echo "paper: $S not found (the real clip and the motion profiles live there)"; exit 1; fi
# shellcheck source=tools/sim_sequences.sh
. "$(dirname "$0")/sim_sequences.sh"
echo "== simulating the six sequences (once) into build/bench/sim"
simulate_sequences "$B" build/bench/sim 1
mkdir -p "$O"
extra=()
if [ -n "${PAPER_DATASETS:-}" ]; then extra=(--add-datasets "$PAPER_DATASETS"); fi
start=$(date +%s)
for sweep in paper paper_loop paper_keypoint_cap; do
  echo "== sweep configs/sweeps/$sweep.yaml -> $O/$sweep.sqlite"
  # shellcheck disable=SC2086
  "$B" bench sweep --config "configs/sweeps/$sweep.yaml" --db "$O/$sweep.sqlite" --jobs "${PAPER_JOBS:-1}" \
    --engine "${PAPER_ENGINE:-local}" "${extra[@]}" ${PAPER_FLAGS:-}
  for format in markdown latex csv; do
    ext=$format; [ "$format" = markdown ] && ext=md; [ "$format" = latex ] && ext=tex
    "$B" bench report --db "$O/$sweep.sqlite" --format "$format" --unit mm --out "$O/$sweep.$ext" \
      $([ "$format" = latex ] && echo --standalone)
  done
  "$B" bench plot --db "$O/$sweep.sqlite" --out "$O/${sweep}_figures" --unit mm
done
echo "== paper: done in $(( $(date +%s) - start )) s; tables $O/*.md|.tex|.csv, figures $O/*_figures/"
