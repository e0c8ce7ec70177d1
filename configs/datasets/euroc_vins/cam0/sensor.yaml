# EuRoC cam0 (MT9M034, left) with VINS-Fusion's pinhole calibration, the one DL-VINS points to
# (config/euroc/cam0_pinhole.yaml). Not EuRoC's own mav0/cam0/sensor.yaml (fx 458.654 ...).
# Intrinsics: ../shared/data/calibration/euroc/brytsknguyen_VINS-Fusion/cam0_pinhole.yaml
#   (HKUST-Aerial-Robotics/VINS-Fusion config/euroc/cam0_pinhole.yaml), projection_parameters
#   fx fy cx cy and distortion_parameters k1 k2 p1 p2, copied digit for digit.
# T_BS: body_T_cam0 of euroc_stereo_imu_config.yaml / DL-VINS euroc stereo_gftt_cpu.yaml (VINS-Fusion's
#   body_T_cam = camera pose in the IMU frame = dlvins T_B_C, row-major; no conversion); it equals
#   EuRoC's own cam0 T_BS.
sensor_type: camera
comment: EuRoC cam0, VINS-Fusion cam0_pinhole.yaml
T_BS:
  cols: 4
  rows: 4
  data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 20
resolution: [752, 480]
camera_model: pinhole
intrinsics: [4.6115862106007575e+02, 4.5975286598073296e+02, 3.6265929181685937e+02, 2.4852105668448124e+02]
distortion_model: radial-tangential
distortion_coefficients: [-2.9545645106987750e-01, 8.6623215640186171e-02, 2.0132892276082517e-06, 1.3924531371276508e-05]
