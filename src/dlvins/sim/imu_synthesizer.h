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

/// Measurements of an IMU rigidly mounted at `T_B_I` (IMU frame I to the spline's body frame B;
/// identity: the IMU frame is the body frame), expressed in the IMU frame:
///   gyr = R_I_B omega_B + b_g + n_g                                                    [rad/s]
///   acc = R_W_I^T (a_W(p_I) - g_W) + b_a + n_a,  p_I = p_W_B + R_W_B t_B_I,            [m/s^2]
///   a_W(p_I) = a_W + R_W_B (hat(alpha_B) + hat(omega_B)^2) t_B_I  (lever arm),
/// with g_W = (0, 0, -gravity); biases and white noise are in the IMU frame, discrete noise
/// sigma = density * sqrt(rate), bias steps random_walk * sqrt(1 / rate). An exactly identity
/// `T_B_I` gives the same bits as the body-frame formulas (no rotation or lever arm is applied).
ImuSequence synthesizeImu(const BSplineSE3& spline, Timestamp begin_ns, Timestamp end_ns,
                          const ImuSynthOptions& options, const SE3& T_B_I = SE3());

}  // namespace dlvins::sim
