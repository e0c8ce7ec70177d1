# Matching by mutual nearest neighbour with Lowe's ratio test on the extractor's descriptors (no
# matcher weights): every frame's detections are matched to the previous frame's tracks and, in
# stereo, to cam1's detections.
# Up to 256 tracks, matched against 1024 detections per frame and camera (see lg.yaml; nearest
# neighbours cost 8 ms at 1024): of frame 40's 256 XFeat keypoints on the clip, 93 / 197 have a
# mutual match in frame 41 that agrees with the median flow within 6 px, among 256 / 1024
# candidates there.
tracker:
  max_features: 256
  min_distance_px: 10
  match_candidates: 1024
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
matcher:
  ratio: 0.9
