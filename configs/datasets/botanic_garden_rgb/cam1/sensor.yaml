# Botanic Garden RGB cam1 = right colour camera (DALSA C1930), /dalsa_rgb/right/image_raw, 960x600 at 10 Hz.
# Intrinsics: .../robot-pesg_BotanicGarden/calib/camera_intrinsics/dalsa_rgb1_down.yaml (= the official
#   LVI-SAM config's), copied digit for digit.
# T_BS: T_xsens_rgb1 of calib/extrinsics/calib_chain.yaml ("RGB1 in Xsens coordinates" = T_B_C; no
#   inversion). T_xsens_rgb0^-1 T_xsens_rgb1 agrees with the chain's T_rgb0_rgb1 (baseline 0.2537 m).
sensor_type: camera
comment: Botanic Garden dalsa rgb1 (right), 960x600, calib_chain T_xsens_rgb1
T_BS:
  cols: 4
  rows: 4
  data: [-0.00120822, -0.00094742, 0.99999882, 0.18313715,
         -0.99997156, 0.00744575, -0.00120114, -0.10587443,
         -0.00744461, -0.99997183, -0.00095639, -0.00933521,
          0.0, 0.0, 0.0, 1.0]
rate_hz: 10
resolution: [960, 600]
camera_model: pinhole
intrinsics: [644.4385505412966, 643.5879520187435, 455.1775919513420, 304.1616226347153]
distortion_model: radial-tangential
distortion_coefficients: [-0.057705696896734, 0.086955444511364, 0.0, 0.0]
