# XFeat keypoints (Potje et al., CVPR 2024) tracked by pyramidal Lucas-Kanade; the descriptor head
# is skipped (LK needs none). Weights: models/xfeat/xfeat.pt or ../shared/models/xfeat (see
# `dlvins models`).
# One intra-op thread: the estimator runs on the other core, and LibTorch's OpenMP workers spin
# badly when the cores are busy (measured: 2 threads 4-10x slower than 1 on a loaded 2-core box).
include: ../trackers/lk.yaml  # the shared LK tracker; the keys below override it
extractor:
  preprocess: letterbox
  descriptors: false
  threads: 1
