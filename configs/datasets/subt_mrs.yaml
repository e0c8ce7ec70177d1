# SubT-MRS (superodometry.com; ROS 1 bags), RC7 rig: one camera, 640x480, MEI (unified omni) fisheye, and
# the Epson IMU. Mono: DL-VINS runs these sequences (flash_light, low_light1, low_light2, over_exposure,
# smoke_handheld) monocular.
#   dlvins run --dataset Smoke_Handheld.bag --dataset-config subt_mrs
#
# Where the numbers come from (files under ../shared/data/calibration/subt_mrs/dl_vins_factory/, copied
# from limshoonkit/DL-VINS-Factory-ROS2 config/subt_mrs/; SubT-MRS's own calibration files have no
# public repository):
#   camera   cam_rc7_mei.yaml: MEI xi 1.5831, gamma1 758.315 gamma2 676.649 u0 318.271 v0 239.798,
#            k1 k2 p1 p2 (Kalibr "omni" + radtan in subt_mrs/cam0/sensor.yaml).
#   T_BS     body_T_cam0 of mono_gftt_cpu.yaml ("rgb_camera_to_imu from official calib"): camera pose in
#            the IMU frame = dlvins T_B_C, no conversion; t = (0.195, 0.043, -0.018) m.
#   IMU      acc_n 0.08, gyr_n 0.004, acc_w 4e-5, gyr_w 2e-6 (mono_gftt_cpu.yaml), in subt_mrs/imu0.
#   estimator  gravity 9.81007; max_iterations 10; estimate_td true, initial_td 0 ->
#            estimator.estimate_td / estimator.td; init_max_abias_norm 0.25 -> the initial alignment's
#            estimator.alignment.max_accel_bias; estimate_extrinsic false (the default).
# DL-VINS tracks 160 keypoints 20 px apart on this camera; configs/trackers/lk.yaml, read after this
# file, sets 256 / 30 px: add --set tracker.max_features=160 --set tracker.min_distance_px=20 to match.
#
# Validity mask: DL-VINS masks the fisheye image with its config/subt_mrs/fisheye_mask_rc7.png, which is
# not in ../shared. The MEI model itself is valid over the whole 640x480 image (every pixel's ray lies
# in front of the camera, corners 79 deg off axis; the dataset-config test checks it), so a mask
# computed from the model would keep every pixel. With that file (VINS-Fusion's convention, white =
# usable, the same as dlvins's non-zero = usable; 640x480 grey or colour PNG):
#   --set reader.mask.cam0=/path/to/fisheye_mask_rc7.png
mode: mono
reader:
  calibration: subt_mrs
  topics:
    cam0: /camera_1/image_raw
    imu: /imu/data
  stamp: header
estimator:
  gravity: [0.0, 0.0, -9.81007]
  max_iterations: 10
  max_solver_time_s: 0.04
  estimate_td: true
  td: 0.0
  alignment:
    max_accel_bias: 0.25
