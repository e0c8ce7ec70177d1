# TUM-VI IMU (BMI160), /imu0 at 200 Hz. Noise: ../shared/data/calibration/tum_vi/rpng_open_vins/
# kalibr_imu_chain.yaml (rpng/open_vins config/tum_vi), used by OpenVINS as is: accelerometer 0.0028 /
# random walk 0.00086, gyroscope 0.00016 / random walk 2.2e-05. Its T_i_b is the identity: the IMU is
# the body frame (TUM-VI's ground truth is given in the IMU frame): T_BS = identity.
sensor_type: imu
comment: TUM-VI BMI160, open_vins kalibr_imu_chain.yaml
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0,
         0.0, 1.0, 0.0, 0.0,
         0.0, 0.0, 1.0, 0.0,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 200
gyroscope_noise_density: 0.00016     # [ rad / s / sqrt(Hz) ]
gyroscope_random_walk: 2.2e-05       # [ rad / s^2 / sqrt(Hz) ]
accelerometer_noise_density: 0.0028  # [ m / s^2 / sqrt(Hz) ]
accelerometer_random_walk: 0.00086   # [ m / s^3 / sqrt(Hz) ]
