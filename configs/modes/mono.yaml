# cam0 + IMU: monocular SfM initialization, visual-inertial alignment with scale.
estimator:
  window_size: 10
  pixel_sigma: 1.5
  # Without stereo depth, gravity direction and accelerometer bias trade off in a window that
  # barely rotates: a tight bias prior in the alignment and a weak one on the first window keep
  # the initial gravity within a degree (simulated hand-held: 3 deg without them).
  init_accel_bias_sigma: 0.02
  accel_bias_prior_sigma: 0.15
