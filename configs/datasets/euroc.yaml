# EuRoC MAV / ASL folders (also TUM-VI and dlvins simulate output): 752x480 stereo at 20 Hz.
reader:
  stride: 1
estimator:
  max_accel_bias: 2.5
  max_gyro_bias: 1.0
