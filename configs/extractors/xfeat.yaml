# XFeat (Potje et al., CVPR 2024). Weights: models/xfeat/xfeat.pt or ../shared/models/xfeat (see
# `dlvins models`). Whether its descriptor head runs is the tracker's choice (trackers/*.yaml).
# One intra-op thread: the estimator runs on the other core, and LibTorch's OpenMP workers spin
# badly when the cores are busy (measured: 2 threads 4-10x slower than 1 on a loaded 2-core box).
extractor:
  preprocess: letterbox
  threads: 1
