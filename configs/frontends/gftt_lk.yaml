# Shi-Tomasi corners tracked by pyramidal Lucas-Kanade (VINS-Fusion's front-end).
tracker:
  max_features: 256
  min_distance_px: 30
  window_px: 21
  pyramid_levels: 3
  fb_threshold_px: 0.5
  ransac: true
  ransac_threshold_px: 1.0
  stereo_epipolar_px: 2.0
