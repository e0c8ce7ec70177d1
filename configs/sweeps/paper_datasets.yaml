# The sequences `make paper` runs on (paths relative to this file): the real EuRoC MH_01 clip
# (../shared) and the six simulated 60 s sequences of tools/sim_sequences.sh, which tools/paper.sh
# simulates into build/bench/sim first (the folder tools/sim_bench.sh uses). Add your own with
# `make paper PAPER_DATASETS=my_datasets.yaml` (a file like this one).
datasets:
  - name: MH_01 clip
    group: real
    path: ../../../shared/data/euroc_MH_01_easy_clip
    ground_truth: ../../../shared/data/euroc_gt_tum/MH_01_easy.txt
    max_diff: 0.05
  - {name: sim mh01, group: sim, path: ../../build/bench/sim/mh01,
     ground_truth: ../../build/bench/sim/mh01/mav0/state_groundtruth_estimate0/data.csv}
  - {name: sim v101, group: sim, path: ../../build/bench/sim/v101,
     ground_truth: ../../build/bench/sim/v101/mav0/state_groundtruth_estimate0/data.csv}
  - {name: sim tumvi_room1, group: sim, path: ../../build/bench/sim/tumvi_room1,
     ground_truth: ../../build/bench/sim/tumvi_room1/mav0/state_groundtruth_estimate0/data.csv}
  - {name: sim kaist_circle, group: sim, path: ../../build/bench/sim/kaist_circle,
     ground_truth: ../../build/bench/sim/kaist_circle/mav0/state_groundtruth_estimate0/data.csv}
  - {name: sim udel_gore, group: sim, path: ../../build/bench/sim/udel_gore,
     ground_truth: ../../build/bench/sim/udel_gore/mav0/state_groundtruth_estimate0/data.csv}
  - {name: sim handheld, group: sim, path: ../../build/bench/sim/handheld_preset,
     ground_truth: ../../build/bench/sim/handheld_preset/mav0/state_groundtruth_estimate0/data.csv}
