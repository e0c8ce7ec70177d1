#pragma once
/// \file
/// IMU calibration: pose in the body frame and the continuous-time noise model (Kalibr / EuRoC
/// conventions: white-noise densities and bias random-walk densities).

#include "dlvins/core/se3.h"

namespace dlvins {

/// Continuous-time noise densities; defaults are EuRoC's ADIS16448 values.
struct ImuNoise {
  double gyro_noise_density = 1.6968e-4;   ///< rad / s / sqrt(Hz)
  double gyro_random_walk = 1.9393e-5;     ///< rad / s^2 / sqrt(Hz)
  double accel_noise_density = 2.0e-3;     ///< m / s^2 / sqrt(Hz)
  double accel_random_walk = 3.0e-3;       ///< m / s^3 / sqrt(Hz)
};

struct ImuCalibration {
  SE3 T_B_I;              ///< IMU frame into body frame (identity for EuRoC, where body == IMU)
  double rate_hz = 200.0;
  ImuNoise noise;
};

}  // namespace dlvins
