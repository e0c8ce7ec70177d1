# EuRoC cam1 (MT9M034, right) with VINS-Fusion's pinhole calibration (config/euroc/cam1_pinhole.yaml).
# Intrinsics: ../shared/data/calibration/euroc/brytsknguyen_VINS-Fusion/cam1_pinhole.yaml, copied digit
#   for digit. T_BS: body_T_cam1 of euroc_stereo_imu_config.yaml (= DL-VINS's, = EuRoC's cam1 T_BS).
sensor_type: camera
comment: EuRoC cam1, VINS-Fusion cam1_pinhole.yaml
T_BS:
  cols: 4
  rows: 4
  data: [0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556,
         0.999598781151, 0.0130119051815, 0.0251588363115, 0.0453689425024,
        -0.0253898008918, 0.0179005838253, 0.999517347078, 0.00786212447038,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 20
resolution: [752, 480]
camera_model: pinhole
intrinsics: [4.6009781682258682e+02, 4.5890983492218902e+02, 3.7314916359808268e+02, 2.5440734973672119e+02]
distortion_model: radial-tangential
distortion_coefficients: [-2.9294124381930947e-01, 8.4798002331543665e-02, -2.9984646536002372e-04, 3.0028216325237329e-04]
