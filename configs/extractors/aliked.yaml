# ALIKED (Zhao et al. 2023), variant aliked-n16: the official default, the one aliked_lightglue was
# trained on. Weights: ../shared/models/aliked (see `dlvins models`).
# Two intra-op threads, though the estimator runs on the other core: ALIKED's full-resolution
# stages are our own parallel loops (measured on the EuRoC clip, 2-core box, 3 runs each: stereo
# 14.7 -> 16.3 frames/s, mono 14.4 -> 16.6, same trajectory).
extractor:
  model: aliked-n16
  preprocess: letterbox
  threads: 2
