# SuperPoint v1 (DeTone et al. 2018, MagicLeap weights). Weights: models/superpoint/superpoint_v1.pth
# (non-commercial licence, not shipped; see `dlvins models`).
# One intra-op thread: the estimator runs on the other core, and LibTorch's OpenMP workers spin
# badly when the cores are busy (measured: 2 threads 4-10x slower than 1 on a loaded 2-core box).
extractor:
  preprocess: letterbox
  threads: 1
