# Botanic Garden with the RGB stereo pair (DALSA C1930, /dalsa_rgb/left|right/image_raw, 960x600 at 10 Hz
# in the bags; colour is converted to grey by the reader) and the Xsens IMU (/imu/data, 400 Hz).
#   dlvins run --dataset 1018-00.bag --dataset-config botanic_garden_rgb
#
# Where the numbers come from (files under ../shared/data/calibration/botanic_garden/):
#   cameras  robot-pesg_BotanicGarden/calib/camera_intrinsics/dalsa_rgb0_down.yaml (= DL-VINS's
#            dalsa_rgb0_pinhole_down.yaml), dalsa_rgb1_down.yaml (= the official LVI-SAM config's).
#   T_BS     calib/extrinsics/calib_chain.yaml T_xsens_rgb0, T_xsens_rgb1 (camera in Xsens coordinates =
#            T_B_C, no inversion); baseline 0.2538 m, the chain's T_rgb0_rgb1 agrees.
#            NB the chain is not closed: T_xsens_gray0 * T_gray0_rgb0 puts rgb0 2 cm from T_xsens_rgb0
#            (t 0.1746 0.1321 -0.0008 against 0.1838 0.1479 -0.0087 m). The direct T_xsens_rgbN is used.
#   IMU, estimator  as botanic_garden (DL-VINS noise; VINS-Fusion's random walks swapped, see imu0).
# DL-VINS's comment names the topic /dalsa_color/left/image_raw; the dataset README's table says
# /dalsa_rgb/left/image_raw, used here (--set reader.topics.cam0=... for other bags).
include: botanic_garden.yaml
reader:
  calibration: botanic_garden_rgb
  topics:
    cam0: /dalsa_rgb/left/image_raw
    cam1: /dalsa_rgb/right/image_raw
    imu: /imu/data
