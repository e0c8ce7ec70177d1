# TUM-VI cam1 (right), /cam1/image_raw, 512x512 at 20 Hz, equidistant (KB4).
# Intrinsics: ../shared/data/calibration/tum_vi/rpng_open_vins/kalibr_imucam_chain.yaml cam1, copied
#   digit for digit. T_BS = T_cam_imu^-1 of the chain's cam1 (see cam0/sensor.yaml).
sensor_type: camera
comment: TUM-VI cam1, open_vins kalibr_imucam_chain.yaml (T_BS = T_cam_imu^-1)
T_BS:
  cols: 4
  rows: 4
  data: [-0.9995110484978581, 0.008104079263822521, -0.030199136245891378, -0.05545633914259545,
          0.030299116376600627, 0.012511643720192351, -0.9994625667418545, -0.06925002164224772,
         -0.0077218830287333565, -0.9998888851620987, -0.012751072573940885, -0.047452864807513394,
          0.0, 0.0, 0.0, 1.0]
rate_hz: 20
resolution: [512, 512]
camera_model: pinhole
intrinsics: [190.44236969414825, 190.4344384721956, 252.59949716835982, 254.91723064636983]
distortion_model: equidistant
distortion_coefficients: [0.0034003170790442797, 0.001766278153469831, -0.00266312569781606, 0.0003299517423931039]
