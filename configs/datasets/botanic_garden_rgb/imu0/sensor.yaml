# Botanic Garden IMU: Xsens MTi-680G, /imu/data at 400 Hz (README sensor table; calib/imu_intrinsics/
# xsens_imu_param.yaml update_rate 400). The extrinsics are given in the Xsens frame, the body frame here:
# T_BS = identity.
# Noise: DL-VINS botanic_garden stereo_gftt_cpu.yaml: acc_noise 0.01, gyr_noise 0.002,
# acc_bias_noise 0.00003, gyr_bias_noise 0.00008 (the same as the official ORB-SLAM3 configs
sensor_type: imu
comment: Botanic Garden Xsens MTi-680G, DL-VINS noise
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0,
         0.0, 1.0, 0.0, 0.0,
         0.0, 0.0, 1.0, 0.0,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 400
gyroscope_noise_density: 0.002       # gyr_n [ rad / s / sqrt(Hz) ]
gyroscope_random_walk: 0.00008       # gyr_w [ rad / s^2 / sqrt(Hz) ]
accelerometer_noise_density: 0.01    # acc_n [ m / s^2 / sqrt(Hz) ]
accelerometer_random_walk: 0.00003   # acc_w [ m / s^3 / sqrt(Hz) ]
