# cam0 + IMU: monocular SfM initialization, visual-inertial alignment with scale.
estimator:
  # Without stereo depth, a longer window holds the scale and the tilt better: 60 s simulations
  # (sequential, ATE % of path, seeds 1 / 2, window 10 -> 15): MH_01 0.104 -> 0.125 / 0.083 -> 0.056,
  # V1_01 0.040 -> 0.035 / 0.058 -> 0.056, TUM-VI room1 0.029 -> 0.034 / 0.100 (1 reset) -> 0.038,
  # KAIST circle 0.104 -> 0.041 / 0.062 -> 0.066, UDel gore 0.088 -> 0.099 / 0.076 -> 0.080,
  # hand-held 1.237 -> 0.766 / 0.728 -> 0.655; real clip 0.00658 -> 0.00550 m. It costs about a
  # fifth of the frames/s.
  window_size: 15
  pixel_sigma: 1.5
  # Without stereo depth, gravity direction and accelerometer bias trade off in a window that
  # barely rotates: a tight bias prior in the alignment and a weak one on the first window keep
  # the initial gravity within a degree (simulated hand-held: 3 deg without them).
  alignment:
    accel_bias_prior_sigma: 0.02
  accel_bias_prior_sigma: 0.15
  # A mono landmark joins the solve once seen in 4 frames (VINS-Fusion's rule): fewer, better
  # triangulated points. Sequential 60 s simulations, ATE % of path, 2 -> 4: MH_01 0.156 -> 0.134,
  # V1_01 0.086 -> 0.080, TUM-VI room1 0.068 -> 0.068, KAIST circle 0.263 -> 0.204, UDel gore
  # 0.269 -> 0.275, hand-held 1.218 -> 1.215; real clip 0.00633 -> 0.00603 m (measured before the
  # gauge factor; stereo: no gain).
  min_track_observations: 4
