# Matching by mutual nearest neighbour with Lowe's ratio test on the extractor's descriptors (no
# matcher weights): every frame's detections are matched to the previous frame's tracks and, in
# stereo, to cam1's detections.
tracker:
  max_features: 256
  min_distance_px: 10
  match_candidates: 1024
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
  ratio: 0.9
