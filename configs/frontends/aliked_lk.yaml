# ALIKED keypoints (Zhao et al. 2023) tracked by pyramidal Lucas-Kanade; the SDDH descriptor head is
# skipped. Variant aliked-t16, the fastest (LK needs no descriptors; --set extractor.model=aliked-n16
# for the official default). Weights: ../shared/models/aliked (see `dlvins models`).
# One intra-op thread: the estimator runs on the other core, and LibTorch's OpenMP workers spin
# badly when the cores are busy (measured: 2 threads 4-10x slower than 1 on a loaded 2-core box).
extractor:
  model: aliked-t16
  preprocess: letterbox
  descriptors: false
  threads: 1
tracker:
  max_features: 256
  min_distance_px: 30
  window_px: 21
  pyramid_levels: 3
  fb_threshold_px: 0.5
  ransac: true
  ransac_threshold_px: 1.0
  stereo_epipolar_px: 2.0
