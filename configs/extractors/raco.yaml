# RaCo keypoints + covariances (Shenoi et al. 2026, cvg), ALIKED-n16 descriptors. Weights:
# models/raco/raco.pth from https://github.com/cvg/RaCo/releases (v1.0.0).
# One intra-op thread: the estimator runs on the other core, and LibTorch's OpenMP workers spin
# badly when the cores are busy (measured: 2 threads 4-10x slower than 1 on a loaded 2-core box).
extractor:
  preprocess: letterbox
  threads: 1
