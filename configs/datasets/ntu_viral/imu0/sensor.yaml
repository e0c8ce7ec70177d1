# NTU VIRAL IMU: VectorNav VN100, /imu/imu at 385 Hz (sensors_and_usage.md of ntu-aris/ntu_viral_dataset).
# Its frame is the body frame of the whole setup (sensors_and_usage.md, "IMU"): T_BS = identity.
# Noise: acc_n 6.0e-2, gyr_n 5.0e-3, acc_w 8.0e-5, gyr_w 3.0e-6 from viral_stereo_imu_config.yaml
# (brytsknguyen/VINS-Fusion config/ntuviral), the same as DL-VINS ntu_viral stereo_gftt_cpu.yaml.
sensor_type: imu
comment: NTU VIRAL VectorNav VN100, VINS-Fusion / DL-VINS noise
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0,
         0.0, 1.0, 0.0, 0.0,
         0.0, 0.0, 1.0, 0.0,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 385
gyroscope_noise_density: 5.0e-3    # gyr_n [ rad / s / sqrt(Hz) ]
gyroscope_random_walk: 3.0e-6      # gyr_w [ rad / s^2 / sqrt(Hz) ]
accelerometer_noise_density: 6.0e-2  # acc_n [ m / s^2 / sqrt(Hz) ]
accelerometer_random_walk: 8.0e-5    # acc_w [ m / s^3 / sqrt(Hz) ]
