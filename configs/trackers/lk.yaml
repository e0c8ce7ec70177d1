# The pyramidal Lucas-Kanade tracker every *_lk front-end shares (VINS-Fusion's feature_tracker
# settings): a front-end differs only in the extractor that seeds new tracks. Read after
# configs/extractors/<extractor>.yaml; configs/modes/stereo.yaml narrows the window afterwards.
tracker:
  max_features: 256
  min_distance_px: 30
  window_px: 21
  pyramid_levels: 3
  fb_threshold_px: 0.5
  stereo_epipolar_px: 2.0
# Temporal tracks are verified by fundamental-matrix RANSAC (VINS-Fusion's F_THRESHOLD 1 px).
verifier:
  name: fm_ransac
  threshold_px: 1.0
# LK needs no descriptors: the learned extractors skip their descriptor heads.
extractor:
  descriptors: false
