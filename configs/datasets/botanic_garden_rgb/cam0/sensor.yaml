# Botanic Garden RGB cam0 = left colour camera (DALSA C1930), /dalsa_rgb/left/image_raw (README topic
# table; DL-VINS's dalsa_rgb0_pinhole_down.yaml comment says /dalsa_color/left/image_raw instead),
# 960x600 at 10 Hz in the rosbags; the reader converts colour to grey.
# Intrinsics: .../robot-pesg_BotanicGarden/calib/camera_intrinsics/dalsa_rgb0_down.yaml
#   (= DL-VINS dalsa_rgb0_pinhole_down.yaml), copied digit for digit.
# T_BS: T_xsens_rgb0 of calib/extrinsics/calib_chain.yaml ("RGB0 in Xsens coordinates" = T_B_C; no
#   inversion).
sensor_type: camera
comment: Botanic Garden dalsa rgb0 (left), 960x600, calib_chain T_xsens_rgb0
T_BS:
  cols: 4
  rows: 4
  data: [-0.00140533, -0.00896721, 0.99995881, 0.18377395,
         -0.99999022, 0.0042065, -0.00136765, 0.14789743,
         -0.00419407, -0.99995095, -0.00897304, -0.0087318,
          0.0, 0.0, 0.0, 1.0]
rate_hz: 10
resolution: [960, 600]
camera_model: pinhole
intrinsics: [642.9165664800531, 641.9171825800378, 460.1840658156501, 308.5846449100310]
distortion_model: radial-tangential
distortion_coefficients: [-0.060164620903866, 0.094005180631043, 0.0, 0.0]
