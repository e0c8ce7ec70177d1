# RaCo keypoints (Shenoi et al. 2026, cvg) tracked by pyramidal Lucas-Kanade; descriptors (ALIKED-n16
# SDDH) skipped. Weights: models/raco/raco.pth from https://github.com/cvg/RaCo/releases (v1.0.0).
# One intra-op thread: the estimator runs on the other core, and LibTorch's OpenMP workers spin
# badly when the cores are busy (measured: 2 threads 4-10x slower than 1 on a loaded 2-core box).
extractor:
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
