# NTU VIRAL (ntu-aris/ntu_viral_dataset; ROS 1 bags): stereo 752x480 at 10 Hz, VectorNav VN100 IMU at
# 385 Hz.
#   dlvins run --dataset eee_01.bag --dataset-config ntu_viral
#
# cam0 is the RIGHT camera (/right/image_raw), cam1 the LEFT (/left/image_raw): the convention of
# brytsknguyen/VINS-Fusion's config/ntuviral and of DL-VINS's ntu_viral launch file ("NTU VIRAL
# convention: cam0 = right, cam1 = left"), kept here so that the numbers stay those of the references.
#
# Where the numbers come from (files under ../shared/data/calibration/ntu_viral/):
#   cameras  brytsknguyen_VINS-Fusion/camRight.yaml (cam0: fx 431.3364) and camLeft.yaml (cam1:
#            fx 425.0259), PINHOLE radtan; ntu_viral_dataset/sensor_calibration.md describes the
#            pinhole calibration (fx fy cx cy k1 k2 p1 p2) without numbers.
#   T_BS     body_T_cam0/1 of brytsknguyen_VINS-Fusion/viral_stereo_imu_config.yaml (= DL-VINS
#            dl_vins_factory/stereo_gftt_cpu.yaml): the camera's pose in the IMU (body) frame = dlvins
#            T_B_C, no conversion. Baseline 0.259 m; cam1 (left) sits at x = -0.259 m in cam0 (right).
#   IMU      acc_n 0.06, gyr_n 0.005, acc_w 8e-5, gyr_w 3e-6 (both references), in ntu_viral/imu0; the
#            IMU is the body frame (sensors_and_usage.md).
#   estimator  gravity 9.81007; DL-VINS max_iterations 10; estimate_extrinsic true in both references
#            ("initial guess only") -> estimator.estimate_extrinsics; td 0.
#   stereo   the cameras are triggered together, their stamps differ by at most 3 ms
#            (sensors_and_usage.md; VINS-Fusion's pairing threshold is 3 ms): pairs within 5 ms, far
#            below the 100 ms frame period.
# DL-VINS tracks 256 keypoints 15 px apart (min_feature_distance 15); configs/trackers/lk.yaml, read
# after this file, sets tracker.min_distance_px 30: add --set tracker.min_distance_px=15 to match.
# Ground truth (Leica prism) is the prism's position, 0.4 m from the body: see the dataset's
# evaluation_tutorial.md (T_B_prism) before comparing.
reader:
  calibration: ntu_viral
  topics:
    cam0: /right/image_raw
    cam1: /left/image_raw
    imu: /imu/imu
  stamp: header
  sync_tolerance_ns: 5000000
estimator:
  gravity: [0.0, 0.0, -9.81007]
  max_iterations: 10
  max_solver_time_s: 0.04
  estimate_extrinsics: true
  td: 0.0
