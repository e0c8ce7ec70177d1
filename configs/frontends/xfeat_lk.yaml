# XFeat keypoints (Potje et al., CVPR 2024) tracked by pyramidal Lucas-Kanade; the descriptor head
# is skipped (LK needs none). Weights: models/xfeat/xfeat.pt or ../shared/models/xfeat (see
# `dlvins models`).
extractor:
  preprocess: letterbox
  descriptors: false
tracker:
  max_features: 256
  min_distance_px: 30
  window_px: 21
  pyramid_levels: 3
  fb_threshold_px: 0.5
  ransac: true
  ransac_threshold_px: 1.0
  stereo_epipolar_px: 2.0
