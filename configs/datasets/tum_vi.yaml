# TUM-VI (512x512 "dataset-*_512_16" bags or their EuRoC-layout folders): stereo 512x512 at 20 Hz,
# equidistant (Kannala-Brandt KB4) fisheye, BMI160 IMU at 200 Hz; not in the paper (OpenVINS's config).
#   dlvins run --dataset dataset-room1_512_16.bag --dataset-config tum_vi
#   dlvins run --dataset dataset-room1_512_16/ --dataset-config tum_vi   (replaces the folder's sensor.yaml)
#
# Where the numbers come from (files under ../shared/data/calibration/tum_vi/rpng_open_vins/, = rpng/
# open_vins config/tum_vi/, from TUM-VI's Kalibr calibration):
#   cameras  kalibr_imucam_chain.yaml camN intrinsics [fu fv cu cv] and distortion_coeffs [k1..k4]
#            (distortion_model equidistant).
#   T_BS     the chain's T_cam_imu (IMU into camera) inverted: T_B_C = T_cam_imu^-1 = [R^T, -R^T t].
#            Baseline 0.1011 m, cam1 at +x of cam0.
#   IMU      kalibr_imu_chain.yaml noise (acc 0.0028 / 0.00086, gyro 0.00016 / 2.2e-5), rate 200 Hz,
#            T_i_b identity (IMU = body).
# Masks: OpenVINS masks the dark corners outside the lens circle (mask_tumvi0.png, mask_tumvi1.png;
# white = masked there). Those files are not copied; tum_vi/mask_cam0.png and mask_cam1.png are our own,
# generated from the lens circle fitted to them (centre and radius in the dataset-config test, which
# writes them with DLVINS_WRITE_DATASET_MASKS=1, compares them to OpenVINS's when ../shared is present,
# and checks that no keypoint lands outside). dlvins's convention: non-zero = usable. The circle lies
# about 92 deg off axis (r 307 px, f 191 px), so it mostly cuts what the front-end already drops
# (bearings behind the image plane); the masks keep the dark rim out. Without masks:
#   --set reader.mask.cam0= --set reader.mask.cam1=
reader:
  calibration: tum_vi
  topics:
    cam0: /cam0/image_raw
    cam1: /cam1/image_raw
    imu: /imu0
  stamp: header
  mask:
    cam0: tum_vi/mask_cam0.png
    cam1: tum_vi/mask_cam1.png
