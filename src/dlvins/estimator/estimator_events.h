#pragma once
/// \file
/// What the Estimator tells its consumers (a loop closer, a map, a viewer), drained with
/// `Estimator::takeEvents()` after each addFrame. Plain values: no Ceres or window type.
///
/// Frames. `odom`: the odometry frame, gravity-aligned (z up), continuous across resets (after a
/// reset the new window frame is placed where IMU dead reckoning from the last published state
/// puts the body); odometry.tum holds T_odom_B. `W`: the corrected world frame, T_W_B = T_W_odom *
/// T_odom_B with the last `Estimator::setDriftCorrection` (identity until one is set). `B`: the
/// body (IMU) frame; `C`: a camera frame. Every pose maps points of its right frame into its left.

#include <cstdint>
#include <memory>
#include <variant>
#include <vector>

#include <Eigen/Core>

#include "dlvins/core/se3.h"
#include "dlvins/core/timestamp.h"
#include "dlvins/estimator/estimator_failure.h"
#include "dlvins/frontend/feature_frame.h"

namespace dlvins::estimator {

/// The newest state after a frame.
struct StateEstimate {
  Timestamp t_ns = 0;  ///< in the IMU clock: the image stamp + the td the frame was integrated with
  SE3 T_odom_B;        ///< body pose in the odometry frame (what odometry.tum holds)
  SE3 T_W_B;           ///< T_W_odom * T_odom_B, with the drift correction of that frame
  Eigen::Vector3d v_odom = Eigen::Vector3d::Zero();  ///< body velocity in the odometry frame [m/s]
  Eigen::Vector3d ba = Eigen::Vector3d::Zero();      ///< accelerometer bias [m/s^2]
  Eigen::Vector3d bg = Eigen::Vector3d::Zero();      ///< gyroscope bias [rad/s]
};

/// One published state per initialized frame (the value addFrame returns).
struct StateEvent {
  std::uint64_t frame_id = 0;  ///< the estimator's frame counter (0, 1, ... over its lifetime)
  std::uint64_t seq = 0;       ///< the FeatureFrame's seq
  StateEstimate state;
};

/// A landmark with a depth estimate, in the odometry frame.
struct LandmarkPosition {
  std::uint64_t id = 0;                              ///< the track id of the FeatureFrame
  Eigen::Vector3d p_odom = Eigen::Vector3d::Zero();  ///< [m]
};

/// A keyframe entering or leaving the sliding window. Every frame in the window but the newest is
/// a keyframe: a frame enters once the keyframe decision of the next frame keeps it (at an
/// initialization: every window frame but the newest), and leaves when it is marginalized as the
/// oldest, or when a reset discards the window. Per keyframe: Entered, then Marginalized or
/// Discarded; at most window_size keyframes are alive.
struct KeyframeEvent {
  enum class Kind {
    Entered,       ///< estimate after the solve of the frame that made it a keyframe
    Marginalized,  ///< the final estimate (the last solve it took part in)
    Discarded,     ///< a reset cleared the window: the estimate of the last published solve, no landmarks
  };
  Kind kind = Kind::Entered;
  std::uint64_t frame_id = 0;  ///< the estimator's frame counter (matches StateEvent::frame_id)
  std::uint64_t seq = 0;       ///< features->seq
  Timestamp t_ns = 0;          ///< state time in the IMU clock (image stamp features->t_ns + td)
  SE3 T_odom_B;                ///< body pose in the odometry frame
  SE3 T_W_B;                   ///< T_W_odom * T_odom_B, with the drift correction of that moment
  /// The FeatureFrame as the estimator received it (ids, keypoints_px, bearings per camera).
  std::shared_ptr<const frontend::FeatureFrame> features;
  /// Landmarks observed by cam0 in this frame that have a depth estimate (ordered by id).
  std::vector<LandmarkPosition> landmarks;
  std::vector<SE3> T_B_C;  ///< extrinsics of each camera used by that estimate
};

/// The estimator reset; it re-initializes on the following frames.
struct ResetEvent {
  Timestamp t_ns = 0;  ///< image stamp of the frame that failed
  int resets = 0;      ///< resets so far, this one included
  Failure failure;
};

using EstimatorEvent = std::variant<StateEvent, KeyframeEvent, ResetEvent>;

const char* name(KeyframeEvent::Kind kind);  ///< "entered", "marginalized", "discarded"

}  // namespace dlvins::estimator
