# Botanic Garden cam1 = right grey camera (DALSA M1930), /dalsa_gray/right/image_raw, 960x600 at 10 Hz.
# Intrinsics: .../robot-pesg_BotanicGarden/calib/camera_intrinsics/dalsa_gray1_down.yaml
#   (= config/VINS-Fusion/dalsa_cam1_pinhole_down.yaml), copied digit for digit.
# T_BS: T_xsens_gray1 of calib/extrinsics/calib_chain.yaml ("Gray1 in Xsens coordinates" = T_B_C; no
#   inversion) = DL-VINS's body_T_cam1. T_xsens_gray0^-1 T_xsens_gray1 agrees with the chain's
#   T_gray0_gray1 (baseline 0.25416 m) to 1.1 mm.
sensor_type: camera
comment: Botanic Garden dalsa gray1 (right), 960x600, calib_chain T_xsens_gray1
T_BS:
  cols: 4
  rows: 4
  data: [-0.00406537, 0.0128982, 0.99990855, 0.17295013,
         -0.99998236, -0.00438248, -0.00400914, -0.12155995,
          0.00433036, -0.99990721, 0.01291578, 0.06682273,
          0.0, 0.0, 0.0, 1.0]
rate_hz: 10
resolution: [960, 600]
camera_model: pinhole
intrinsics: [645.5637158104681, 644.6523115974766, 471.2755868675698, 304.2698424873490]
distortion_model: radial-tangential
distortion_coefficients: [-0.060194715488128, 0.097872361377687, 0.0, 0.0]
