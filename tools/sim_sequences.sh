# The six simulated 60 s sequences that follow real motion profiles (../shared/data), shared by
# tools/sim_bench.sh and tools/paper.sh. Source it, then: simulate_sequences DLVINS OUT_DIR [SEED].
# Each sequence is simulated once into OUT_DIR/<name> and kept; delete it to re-render.
S=${S:-../shared/data}
# name | simulate arguments
SIM_SEQUENCES=(
  "mh01|--profile $S/euroc_gt_tum/MH_01_easy.txt --start 30"
  "v101|--profile $S/euroc_gt_tum/V1_01_easy.txt --start 30"
  "tumvi_room1|--profile $S/motion_profiles/tum_vi/dataset-room1_512_16.txt --start 10"
  "kaist_circle|--profile $S/motion_profiles/kaist_vio/circle.txt --start 10"
  "udel_gore|--profile $S/motion_profiles/openvins_sim/udel_gore.txt --start 10 --world hall"
  "handheld_preset|--preset handheld"
)

simulate_sequences() {
  local bin=$1 out=$2 seed=${3:-1} entry name args
  mkdir -p "$out"
  for entry in "${SIM_SEQUENCES[@]}"; do
    name=${entry%%|*}; args=${entry#*|}
    if [ ! -d "$out/$name/mav0" ]; then
      # Into a temporary folder, moved into place when complete: an interrupted simulation is not
      # taken for a sequence next time.
      rm -rf "${out:?}/$name.partial"
      # shellcheck disable=SC2086
      if "$bin" simulate --out "$out/$name.partial" --duration 60 --seed "$seed" $args > "$out/simulate_$name.log" 2>&1; then
        rm -rf "${out:?}/$name" && mv "$out/$name.partial" "$out/$name"
      else
        echo "$name: simulate failed, see $out/simulate_$name.log"; rm -rf "${out:?}/$name.partial"
      fi
    fi
  done
}
