# EuRoC with the calibration VINS-Fusion and DL-VINS run it with (the paper's EuRoC setting): folders
# (mav0/) or EuRoC's ROS 1 bags, stereo 752x480 at 20 Hz, ADIS16448 IMU at 200 Hz.
#   dlvins run --dataset MH_01_easy.bag --dataset-config euroc_vins
#   dlvins run --dataset MH_01_easy/ --dataset-config euroc_vins   (replaces the folder's own sensor.yaml)
#
# Where the numbers come from (files under ../shared/data/calibration/euroc/):
#   cameras  brytsknguyen_VINS-Fusion/cam0_pinhole.yaml, cam1_pinhole.yaml (= HKUST-Aerial-Robotics/
#            VINS-Fusion config/euroc/*_pinhole.yaml, what DL-VINS's euroc stereo_gftt_cpu.yaml points
#            to): PINHOLE fx 461.1586 fy 459.7529 cx 362.6593 cy 248.5211 for cam0. EuRoC's own
#            mav0/cam0/sensor.yaml has fx 458.654 fy 457.296 cx 367.215 cy 248.375 and other
#            distortion (configs/datasets/euroc.yaml uses that one).
#   T_BS     body_T_cam0/1 of euroc_stereo_imu_config.yaml and dl_vins_factory/stereo_gftt_cpu.yaml.
#            VINS-Fusion's body_T_camX is the camera's pose in the body (IMU) frame, row-major: it is
#            dlvins's T_B_C as is (no conversion); it equals EuRoC's own cam T_BS.
#   IMU      acc_n 0.1, gyr_n 0.01, acc_w 0.001, gyr_w 0.0001 (both references), in euroc_vins/imu0;
#            body = IMU (T_BS identity), as in EuRoC.
#   estimator  g_norm / gravity 9.81007; DL-VINS max_iterations 10 (VINS-Fusion: 8), max_solver_time
#            0.04 s (dlvins's default); estimate_extrinsic false and td 0 (dlvins's defaults).
# DL-VINS's GFTT+LK front-end tracks 256 keypoints (max_tracked_keypoints), configs/trackers/lk.yaml's
# tracker.max_features too.
include: euroc.yaml
reader:
  calibration: euroc_vins
  topics:
    cam0: /cam0/image_raw
    cam1: /cam1/image_raw
    imu: /imu0
  stamp: header
estimator:
  gravity: [0.0, 0.0, -9.81007]
  max_iterations: 10
  max_solver_time_s: 0.04
