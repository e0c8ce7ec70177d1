# The loop-closed table (`make paper`): odometry and loop-closed ATE (the final pose graph,
# loop_final.tum) with BoW loop closure, on the sequences of paper_datasets.yaml.
name: paper_loop
dataset_files: [paper_datasets.yaml]
frontends: [gftt_lk, xfeat_lk]
modes: [stereo, mono]
loops: [bow]
repeats: 3
timeout_s: 1800
