# The keypoint-cap ablation (`make paper`): ATE against the front-end's keypoint cap N_max.
name: paper_keypoint_cap
dataset_files: [paper_datasets.yaml]
frontends: [gftt_lk, xfeat_lk]
modes: [stereo, mono]
repeats: 1
axes: {tracker.max_features: [128, 192, 256, 384]}
timeout_s: 1800
