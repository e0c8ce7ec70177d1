# EuRoC IMU (ADIS16448, 200 Hz) with the noise VINS-Fusion and DL-VINS run it with: acc_n 0.1,
# gyr_n 0.01, acc_w 0.001, gyr_w 0.0001 (euroc_stereo_imu_config.yaml; DL-VINS euroc
# stereo_gftt_cpu.yaml acc_noise / gyr_noise / acc_bias_noise / gyr_bias_noise), 5-60x EuRoC's
# own Allan figures. VINS-Fusion uses them as continuous-time densities, as dlvins does.
# The IMU is the body frame (EuRoC; VINS-Fusion's body = IMU): T_BS = identity.
sensor_type: imu
comment: EuRoC ADIS16448, VINS-Fusion / DL-VINS noise
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0,
         0.0, 1.0, 0.0, 0.0,
         0.0, 0.0, 1.0, 0.0,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 200
gyroscope_noise_density: 0.01      # gyr_n [ rad / s / sqrt(Hz) ]
gyroscope_random_walk: 0.0001      # gyr_w [ rad / s^2 / sqrt(Hz) ]
accelerometer_noise_density: 0.1   # acc_n [ m / s^2 / sqrt(Hz) ]
accelerometer_random_walk: 0.001   # acc_w [ m / s^3 / sqrt(Hz) ]
