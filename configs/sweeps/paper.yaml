# The paper's main table (`make paper`): every front-end whose weights are here (SuperPoint, RaCo
# and the official LightGlue files cannot be had offline: add superpoint_lk, raco_lk, *_lg once
# installed, see `dlvins models`) x stereo/mono x the sequences of paper_datasets.yaml x 3 repeats.
# xfeat_lg runs XFeat's LighterGlue with the 3 trained layers we have (../shared/models/xfeat).
name: paper
dataset_files: [paper_datasets.yaml]
frontends: [gftt_lk, xfeat_lk, aliked_lk, xfeat_lg]
modes: [stereo, mono]
repeats: 3
timeout_s: 1800
