# TUM-VI cam0 (left), /cam0/image_raw, 512x512 at 20 Hz, equidistant (Kannala-Brandt KB4) fisheye.
# Intrinsics: ../shared/data/calibration/tum_vi/rpng_open_vins/kalibr_imucam_chain.yaml cam0
#   (rpng/open_vins config/tum_vi/kalibr_imucam_chain.yaml, from TUM-VI's Kalibr calibration):
#   intrinsics [fu fv cu cv], distortion_coeffs [k1 k2 k3 k4], copied digit for digit.
# T_BS: the chain gives T_cam_imu (IMU into camera: R_ItoC, p_IinC); dlvins wants the camera's pose in
#   the IMU frame, T_B_C = T_imu_cam = T_cam_imu^-1 = [R^T, -R^T t], computed in double precision
#   (the test inverts the chain again and compares).
sensor_type: camera
comment: TUM-VI cam0, open_vins kalibr_imucam_chain.yaml (T_BS = T_cam_imu^-1)
T_BS:
  cols: 4
  rows: 4
  data: [-0.9995250378696743, 0.0075019185074052044, -0.02989013031643309, 0.045574835649698026,
          0.029615343885863205, -0.03439736061393144, -0.998969345370175, -0.07116180183799704,
         -0.008522328211654736, -0.9993800792498829, 0.03415885127385616, -0.04468125411714437,
          0.0, 0.0, 0.0, 1.0]
rate_hz: 20
resolution: [512, 512]
camera_model: pinhole
intrinsics: [190.97847715128717, 190.9733070521226, 254.93170605935475, 256.8974428996504]
distortion_model: equidistant
distortion_coefficients: [0.0034823894022493434, 0.0007150348452162257, -0.0020532361418706202, 0.00020293673591811182]
