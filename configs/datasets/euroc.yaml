# EuRoC MAV / ASL folders (also TUM-VI and dlvins simulate output): 752x480 stereo at 20 Hz, with the
# folder's own calibration (mav0/camN/sensor.yaml, imu0/sensor.yaml). For VINS-Fusion's / DL-VINS's
# pinhole calibration of EuRoC use euroc_vins.
# EuRoC's ROS 1 bags (MH_01_easy.bag, ...) carry no calibration: they need euroc_vins, or
# --set reader.calibration=PATH/mav0 (a folder of the same sequence). Topics of EuRoC's bags (the
# readers' defaults too):
reader:
  stride: 1
  topics:
    cam0: /cam0/image_raw
    cam1: /cam1/image_raw
    imu: /imu0
estimator:
  max_accel_bias: 2.5
  max_gyro_bias: 1.0
