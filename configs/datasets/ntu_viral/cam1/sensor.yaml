# NTU VIRAL cam1 = the LEFT camera (/left/image_raw).
# Intrinsics: ../shared/data/calibration/ntu_viral/brytsknguyen_VINS-Fusion/camLeft.yaml
#   (brytsknguyen/VINS-Fusion config/ntuviral/camLeft.yaml), copied digit for digit.
# T_BS: body_T_cam1 of viral_stereo_imu_config.yaml (= DL-VINS's); no conversion.
sensor_type: camera
comment: NTU VIRAL left camera (cam1), brytsknguyen VINS-Fusion camLeft.yaml
T_BS:
  cols: 4
  rows: 4
  data: [0.02183084, -0.01312053, 0.99967558, 0.00552943,
         0.99975965, 0.00230088, -0.02180248, -0.12431302,
        -0.00201407, 0.99991127, 0.01316761, 0.01614686,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 10
resolution: [752, 480]
camera_model: pinhole
intrinsics: [4.250258563372763e+02, 4.267976260903337e+02, 3.860151866550880e+02, 2.419130336743440e+02]
distortion_model: radial-tangential
distortion_coefficients: [-0.288105327549552, 0.074578284234601, 7.784489598138802e-04, -2.277853975035461e-04]
