# ALIKED keypoints (Zhao et al. 2023) tracked by pyramidal Lucas-Kanade; the SDDH descriptor head is
# skipped. Variant aliked-t16, the fastest (LK needs no descriptors; --set extractor.model=aliked-n16
# for the official default). Weights: ../shared/models/aliked (see `dlvins models`).
# Two intra-op threads, though the estimator runs on the other core: ALIKED's full-resolution
# stages are our own parallel loops (measured on the EuRoC clip, 2-core box, 3 runs each: stereo
# 14.7 -> 16.3 frames/s, mono 14.4 -> 16.6, same trajectory). xfeat_lk keeps one: two gave no
# measurable gain there.
include: ../trackers/lk.yaml  # the shared LK tracker; the keys below override it
extractor:
  model: aliked-t16
  preprocess: letterbox
  descriptors: false
  threads: 2
