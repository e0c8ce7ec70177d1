#pragma once
/// \file
/// IMU measurements from the spline's analytic derivatives, with white noise and random-walk
/// biases from the continuous-time densities (Kalibr / EuRoC conventions).

#include <cstdint>
#include <vector>

#include "dlvins/core/imu_params.h"
#include "dlvins/core/packets.h"
#include "dlvins/sim/bspline_se3.h"

namespace dlvins::sim {

struct ImuSynthOptions {
  double rate_hz = 200.0;
  ImuNoise noise;                      ///< EuRoC ADIS16448 densities by default
  double gravity = 9.81;               ///< [m/s^2], along -z of the world
  double initial_gyro_bias_sigma = 0.01;   ///< spread of the initial gyro bias [rad/s]
  double initial_accel_bias_sigma = 0.05;  ///< spread of the initial accelerometer bias [m/s^2]
  /// No white noise, no bias (neither initial nor random walk): the exact kinematic signal.
  bool noise_free = false;
  std::uint64_t seed = 1;
};

/// Samples at begin, begin + 1/rate, ... <= end, with the true biases at each sample.
struct ImuSequence {
  std::vector<ImuSample> samples;
  std::vector<Eigen::Vector3d> gyro_bias;   ///< b_g at each sample [rad/s]
  std::vector<Eigen::Vector3d> accel_bias;  ///< b_a at each sample [m/s^2]
};

/// Body frame B is the IMU frame: gyr = omega_B + b_g + n_g, acc = R_W_B^T (a_W - g_W) + b_a + n_a
/// with g_W = (0, 0, -gravity); discrete noise sigma = density * sqrt(rate), bias steps
/// random_walk * sqrt(1 / rate).
ImuSequence synthesizeImu(const BSplineSE3& spline, Timestamp begin_ns, Timestamp end_ns, const ImuSynthOptions& options);

}  // namespace dlvins::sim
