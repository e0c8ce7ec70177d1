# Botanic Garden cam0 = left grey camera (DALSA M1930), /dalsa_gray/left/image_raw, as the rosbags carry
# it: downsampled to 960x600 at 10 Hz (README note 2 of robot-pesg/BotanicGarden).
# Intrinsics: ../shared/data/calibration/botanic_garden/robot-pesg_BotanicGarden/calib/camera_intrinsics/
#   dalsa_gray0_down.yaml (= config/VINS-Fusion/dalsa_cam0_pinhole_down.yaml, what DL-VINS uses), PINHOLE
#   fx fy cx cy, k1 k2 (p1 = p2 = 0), copied digit for digit.
# T_BS: T_xsens_gray0 of calib/extrinsics/calib_chain.yaml (Kalibr chain; "Gray0 in Xsens coordinates",
#   i.e. the camera's pose in the Xsens IMU frame = dlvins T_B_C; no inversion). DL-VINS's body_T_cam0 and
#   the official VINS-Fusion body_T_cam0 are the same numbers.
sensor_type: camera
comment: Botanic Garden dalsa gray0 (left), 960x600, calib_chain T_xsens_gray0
T_BS:
  cols: 4
  rows: 4
  data: [-0.00375313, 0.01609339, 0.99986345, 0.17517298,
         -0.99997267, -0.00642959, -0.00365005, 0.13259005,
          0.00636997, -0.99984982, 0.01611708, 0.0670137,
          0.0, 0.0, 0.0, 1.0]
rate_hz: 10
resolution: [960, 600]
camera_model: pinhole
intrinsics: [643.5951111267952, 642.6656126857330, 475.2215406900663, 307.4120184196884]
distortion_model: radial-tangential
distortion_coefficients: [-0.061606731291039, 0.100129900708930, 0.0, 0.0]
