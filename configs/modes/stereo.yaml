# Stereo + IMU.
estimator:
  window_size: 10
  pixel_sigma: 1.5
