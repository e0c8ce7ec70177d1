#pragma once
/// \file
/// Visual-inertial alignment for initialization (after VINS-Mono, Qin et al. 2018): from an
/// up-to-scale visual structure (camera poses in a reference frame r, e.g. the first camera) and
/// the IMU preintegrations between its keyframes, recover the gyroscope bias, then velocities,
/// gravity and metric scale by linear least squares, and refine gravity on its tangent space
/// with its known magnitude.

#include <optional>
#include <vector>

#include <Eigen/Core>

#include "dlvins/core/se3.h"
#include "dlvins/imu/preintegration.h"

namespace dlvins::init {

/// One keyframe of the visual structure.
struct VisualFrame {
  SE3 T_r_C;                                   ///< camera pose in r, translation up to scale
  const imu::Preintegration* to_next = nullptr;  ///< IMU from this keyframe to the next (null for the last)
};

struct AlignmentOptions {
  double gravity_magnitude = 9.81;  ///< [m/s^2]
  int refine_iterations = 4;
  double min_scale = 1e-6;          ///< a smaller (or negative) scale means the alignment failed
  /// Estimate the accelerometer bias with gravity refinement (VINS-Mono leaves it at zero, which
  /// costs scale and gravity accuracy under weak excitation).
  bool estimate_accel_bias = true;
  double max_accel_bias = 0.5;      ///< a larger estimate means the alignment failed [m/s^2]
  double accel_bias_prior_sigma = 0.1;  ///< zero-mean prior on the bias estimate [m/s^2]
};

struct AlignmentResult {
  double scale = 1.0;                 ///< metric = scale * visual
  Eigen::Vector3d gravity_r;          ///< gravity in r, |g| = gravity_magnitude (points down)
  std::vector<Eigen::Vector3d> velocities_r;  ///< body velocities in r per keyframe [m/s]
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();  ///< [m/s^2]
};

/// Least-squares gyroscope bias from the relative rotations (visual vs. preintegrated). The
/// preintegrations keep their linearization; re-integrate them with the result before alignment.
Eigen::Vector3d estimateGyroBias(const std::vector<VisualFrame>& frames, const SE3& T_B_C);

/// Velocities, gravity and scale. `frames` need preintegrations re-integrated with the gyro
/// bias. nullopt when the problem is degenerate or the scale comes out non-positive.
std::optional<AlignmentResult> alignVisualInertial(const std::vector<VisualFrame>& frames, const SE3& T_B_C,
                                                   const AlignmentOptions& options = {});

/// Rotation R_w_r that takes gravity in r to (0, 0, -g) in a gravity-aligned world w (yaw zero).
Eigen::Matrix3d gravityAlignedRotation(const Eigen::Vector3d& gravity_r);

}  // namespace dlvins::init
