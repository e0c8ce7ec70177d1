# NTU VIRAL cam0 = the RIGHT camera (/right/image_raw), as in VINS-Fusion's and DL-VINS's NTU VIRAL
# configs ("NTU VIRAL convention: cam0 = right, cam1 = left").
# Intrinsics: ../shared/data/calibration/ntu_viral/brytsknguyen_VINS-Fusion/camRight.yaml
#   (brytsknguyen/VINS-Fusion config/ntuviral/camRight.yaml; DL-VINS config/ntu_viral/camRight.yaml),
#   PINHOLE fx fy cx cy, k1 k2 p1 p2 copied digit for digit. The dataset's sensor_calibration.md
#   (ntu-aris/ntu_viral_dataset) describes the pinhole-radtan calibration but lists no numbers.
# T_BS: body_T_cam0 of viral_stereo_imu_config.yaml (= DL-VINS ntu_viral stereo_gftt_cpu.yaml):
#   VINS-Fusion's body_T_cam is the camera's pose in the IMU (body) frame = dlvins T_B_C; no conversion.
sensor_type: camera
comment: NTU VIRAL right camera (cam0), brytsknguyen VINS-Fusion camRight.yaml
T_BS:
  cols: 4
  rows: 4
  data: [-0.01916508, -0.01496218, 0.99970437, 0.00519443,
          0.99974371, 0.01176483, 0.01934191, 0.1347802,
         -0.01205075, 0.99981884, 0.01473287, 0.01465067,
          0.0, 0.0, 0.0, 1.0]
rate_hz: 10
resolution: [752, 480]
camera_model: pinhole
intrinsics: [4.313364265799752e+02, 4.327527965378035e+02, 3.548956286992647e+02, 2.325508916495161e+02]
distortion_model: radial-tangential
distortion_coefficients: [-0.300267420221178, 0.090544063693053, 3.330220891093334e-05, 8.989607188457415e-05]
