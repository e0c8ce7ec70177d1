# Matching by LightGlue (Lindenberger et al., ICCV 2023): every frame's detections are matched to
# the previous frame's tracks and, in stereo, to cam1's detections (one batch of 2). The weights
# follow the extractor (superpoint_lightglue, aliked_lightglue, xfeat-lighterglue, ...; see
# `dlvins models`), or matcher.checkpoint.
# Up to 256 tracks, matched against 512 detections per frame and camera: the detector's 256 best
# change from frame to frame (a tracked point often drops out of them), so more candidates keep
# tracks alive, at LightGlue's quadratic cost. xfeat_lg on the clip (sequential; 2026-12-22),
# candidates 256 / 512 / 1024: stereo ATE 43.6 mm with a reset / 4.9 mm / 5.8 mm, mono not
# initialized / 7.6 mm / 6.0 mm; front-end 73 / 95 / 147 ms per stereo frame (one thread each).
tracker:
  max_features: 256
  min_distance_px: 10
  match_candidates: 512
extractor:
  descriptors: true
# Temporal matches through MAGSAC++ on the essential matrix. 3 px, not 1: detected keypoints sit
# on whole pixels (XFeat) and move by a pixel between frames, where LK tracks to a tenth. xfeat_nn
# on the clip, sequential, threshold 1 / 2 / 3 px: rejected per frame 68 / 38 / 26 of 215 matches;
# mono no initialization / 7.0 mm / 6.5 mm ATE; stereo 10.2 / 5.5 / 4.7 mm (measured before new
# tracks were spaced from each other).
verifier:
  name: magsac
  threshold_px: 3.0
# One matcher thread, as the extractor's: the estimator runs on the other core. xfeat_lg threaded
# on the clip, extractor and matcher on 1 / 2 threads: stereo 12.4 / 10.6 frames/s, mono 21.4 /
# 16.0 (one run each; the machine moves by +-20 %).
matcher:
  filter_threshold: 0.1
  depth_confidence: 0.95
  width_confidence: 0.99
  threads: 1
