# SubT-MRS RC7 IMU (Epson), /imu/data. It is the body frame (the references give the camera in the IMU
# frame): T_BS = identity.
# Noise: DL-VINS subt_mrs mono_gftt_cpu.yaml acc_noise 0.08, gyr_noise 0.004, acc_bias_noise 0.00004,
# gyr_bias_noise 2.0e-6.
# rate_hz: not stated in the references; 0 = unknown (the stamps are used).
sensor_type: imu
comment: SubT-MRS RC7 Epson IMU, DL-VINS noise
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0,
         0.0, 1.0, 0.0, 0.0,
         0.0, 0.0, 1.0, 0.0,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 0
gyroscope_noise_density: 0.004       # gyr_n [ rad / s / sqrt(Hz) ]
gyroscope_random_walk: 2.0e-6        # gyr_w [ rad / s^2 / sqrt(Hz) ]
accelerometer_noise_density: 0.08    # acc_n [ m / s^2 / sqrt(Hz) ]
accelerometer_random_walk: 0.00004   # acc_w [ m / s^3 / sqrt(Hz) ]
