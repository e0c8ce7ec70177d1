# SubT-MRS RC7 rig, cam0 = /camera_1/image_raw, 640x480, MEI unified omnidirectional model (Kalibr "omni"
# + radial-tangential).
# Intrinsics: ../shared/data/calibration/subt_mrs/dl_vins_factory/cam_rc7_mei.yaml
#   (limshoonkit/DL-VINS-Factory-ROS2 config/subt_mrs/cam_rc7_mei.yaml; the SubT-MRS calibration of
#   superodometry.com has no public repository), copied digit for digit. MEI's mirror_parameters xi,
#   projection_parameters gamma1 gamma2 u0 v0 are Kalibr omni's intrinsics [xi, fu, fv, cu, cv];
#   distortion_parameters k1 k2 p1 p2 its radial-tangential coefficients.
# T_BS: body_T_cam0 of DL-VINS subt_mrs mono_gftt_cpu.yaml ("rgb_camera_to_imu from official calib"):
#   VINS-Fusion's body_T_cam = camera pose in the IMU frame = dlvins T_B_C; no conversion.
# rate_hz: not stated in the references; 0 = unknown (the stamps are used).
sensor_type: camera
comment: SubT-MRS RC7 camera_1, MEI (DL-VINS cam_rc7_mei.yaml)
T_BS:
  cols: 4
  rows: 4
  data: [-0.04279531, -0.00237969, 0.99908103, 0.19499356,
         -0.99880330, -0.02359508, -0.04283961, 0.04340662,
          0.02367534, -0.99971877, -0.00136708, -0.01782382,
          0.0, 0.0, 0.0, 1.0]
rate_hz: 0
resolution: [640, 480]
camera_model: omni
intrinsics: [1.583106303248484, 758.3153257832925, 676.6492212772476, 318.27111164892506, 239.79816832491474]
distortion_model: radial-tangential
distortion_coefficients: [-0.059098218173967695, 0.1793477408661115, 0.0016819528105368057, -0.0005887999624264534]
