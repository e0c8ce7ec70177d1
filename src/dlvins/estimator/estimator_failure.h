#pragma once
/// \file
/// Why the Estimator reset (or what the front-end reported): a typed kind plus the message that
/// `Estimator::lastFailure()` has always returned (summary.json compares that text across versions).

#include <string>

namespace dlvins::estimator {

/// The reasons the estimator resets for, and the front-end's own report on a tracked frame.
enum class FailureKind {
  None,             ///< no failure so far
  NoImu,            ///< fewer than two IMU samples between two frames (an IMU gap)
  NonFiniteState,   ///< a window state holds NaN or infinity
  DivergedState,    ///< a window speed above 1e3 m/s or a position beyond 1e7 m
  BiasOutOfRange,   ///< |b_a| > max_accel_bias or |b_g| > max_gyro_bias
  TooFewLandmarks,  ///< fewer than min_tracked_landmarks landmarks with depth in the newest frame
  VelocityJump,     ///< newest velocity changed by more than max_velocity_jump_mps
  PositionJump,     ///< newest position changed by more than max_position_jump_m
  AttitudeJump,     ///< newest attitude changed by more than max_rotation_jump_deg
  /// Not a reset: the FeatureFrame of a tracked frame carried a front-end failure text.
  FrontendFailure,
  /// Not an estimator failure: a restart the run asked for after a fault in the data (an IMU gap,
  /// a clock jump, a camera gap; Estimator::restartAfterDataFault). Not counted in resets().
  DataFault,
};

/// snake_case name of a kind ("none", "no_imu", "non_finite_state", ...), for logs and JSON.
const char* name(FailureKind kind);

struct Failure {
  FailureKind kind = FailureKind::None;
  /// The human-readable message, e.g. "too few tracked landmarks (3)" (`lastFailure()`'s text).
  std::string detail;
  explicit operator bool() const { return kind != FailureKind::None; }
};

}  // namespace dlvins::estimator
