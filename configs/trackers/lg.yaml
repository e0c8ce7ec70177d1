# Matching by LightGlue (Lindenberger et al., ICCV 2023): every frame's detections are matched to
# the previous frame's tracks and, in stereo, to cam1's detections (one batch of 2). The weights
# follow the extractor (superpoint_lightglue, aliked_lightglue, xfeat-lighterglue, ...; see
# `dlvins models`), or matcher.checkpoint.
tracker:
  max_features: 256
  min_distance_px: 10
extractor:
  descriptors: true
verifier:
  name: magsac
  threshold_px: 1.0
matcher:
  filter_threshold: 0.1
  depth_confidence: 0.95
  width_confidence: 0.99
  threads: 1
