# Matching by LightGlue (Lindenberger et al., ICCV 2023): every frame's detections are matched to
# the previous frame's tracks and, in stereo, to cam1's detections (one batch of 2). The weights
# follow the extractor (superpoint_lightglue, aliked_lightglue, xfeat-lighterglue, ...; see
# `dlvins models`), or matcher.checkpoint.
tracker:
  max_features: 256
  min_distance_px: 10
extractor:
  descriptors: true
# Temporal matches through MAGSAC++ on the essential matrix. 3 px, not 1: detected keypoints sit
# on whole pixels (XFeat) and move by a pixel between frames, where LK tracks to a tenth. xfeat_nn
# on the clip, sequential, threshold 1 / 2 / 3 px: rejected per frame 68 / 38 / 26 of 215 matches;
# mono no initialization / 7.0 mm / 6.5 mm ATE; stereo 10.2 / 5.5 / 4.7 mm.
verifier:
  name: magsac
  threshold_px: 3.0
matcher:
  filter_threshold: 0.1
  depth_confidence: 0.95
  width_confidence: 0.99
  threads: 1
