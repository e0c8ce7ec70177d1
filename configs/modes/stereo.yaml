# Stereo + IMU.
estimator:
  window_size: 10
  pixel_sigma: 1.5
# LK window 17 instead of the front-ends' 21 in stereo (this file is read after the front-end's):
# stereo is front-end bound, and a smaller window is cheaper at no loss. gftt_lk, 60 s
# simulations, ATE % of path, 21 -> 17, seed 1: MH_01 0.038 -> 0.036, V1_01 0.028 -> 0.023,
# TUM-VI room1 0.027 -> 0.034, KAIST circle 0.126 -> 0.109, UDel gore 0.048 -> 0.026, hand-held
# 0.042 -> 0.042; seed 2: 0.032 -> 0.035, 0.028 -> 0.026, 0.030 -> 0.023, 0.109 -> 0.108,
# 0.068 -> 0.044, 0.029 -> 0.038. Real clip: gftt_lk 0.00539 -> 0.00476 m, xfeat_lk 0.00542 ->
# 0.00526 m, aliked_lk 0.00479 -> 0.00526 m. Mono keeps 21: there 17 was worse (seed 1 KAIST
# circle 0.041 -> 0.217 %, clip 0.00551 -> 0.00586 m).
tracker:
  window_px: 17
