# Botanic Garden (robot-pesg/BotanicGarden; ROS 1 bags): grey stereo DALSA M1930, downsampled in the bags
# to 960x600 at 10 Hz (raw 1920x1200 at 40 Hz), Xsens MTi-680G IMU at 400 Hz.
#   dlvins run --dataset 1018-00.bag --dataset-config botanic_garden
# (botanic_garden_rgb: the RGB stereo pair instead.)
#
# Where the numbers come from (files under ../shared/data/calibration/botanic_garden/):
#   cameras  robot-pesg_BotanicGarden/calib/camera_intrinsics/dalsa_gray0_down.yaml, dalsa_gray1_down.yaml
#            (the 960x600 calibration; = config/VINS-Fusion/dalsa_cam{0,1}_pinhole_down.yaml, what DL-VINS
#            uses): PINHOLE k1 k2 only (p1 = p2 = 0).
#   T_BS     calib/extrinsics/calib_chain.yaml T_xsens_gray0, T_xsens_gray1 ("GrayN in Xsens
#            coordinates": the camera's pose in the IMU frame, dlvins T_B_C as is; the Kalibr camchain's
#            T_cam_imu would be its inverse). = DL-VINS's body_T_cam0/1. Baseline 0.254 m; the chain's
#            T_gray0_gray1 agrees to 1.1 mm.
#   IMU      DL-VINS stereo_gftt_cpu.yaml noise, in botanic_garden/imu0 (see its comment: the official
#            VINS-Fusion config swaps the two random walks); Xsens frame = body.
#   estimator  gravity 9.81007; DL-VINS max_iterations 10; estimate_extrinsic false, td 0 (defaults).
# Topics: README's table (/dalsa_gray/left|right/image_raw, /imu/data); older bags name the cameras
# /dalsa/gray0/image_raw and /dalsa/gray1/image_raw:
#   --set reader.topics.cam0=/dalsa/gray0/image_raw --set reader.topics.cam1=/dalsa/gray1/image_raw
reader:
  calibration: botanic_garden
  topics:
    cam0: /dalsa_gray/left/image_raw
    cam1: /dalsa_gray/right/image_raw
    imu: /imu/data
  stamp: header
estimator:
  gravity: [0.0, 0.0, -9.81007]
  max_iterations: 10
  max_solver_time_s: 0.04
