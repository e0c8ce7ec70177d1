# Matching by mutual nearest neighbour with Lowe's ratio test on the extractor's descriptors (no
# matcher weights): every frame's detections are matched to the previous frame's tracks and, in
# stereo, to cam1's detections.
tracker:
  max_features: 256
  min_distance_px: 10
  match_candidates: 1024
extractor:
  descriptors: true
verifier:
  name: magsac
  threshold_px: 3.0
matcher:
  ratio: 0.9
