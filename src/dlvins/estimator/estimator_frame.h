#pragma once
/// \file
/// One window frame of the Estimator (internal): parameter blocks and the preintegration from the
/// previous window frame. Heap-allocated, so block addresses stay valid while the window slides.

#include <cstdint>
#include <memory>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "dlvins/estimator/estimator.h"

namespace dlvins::estimator {

struct Estimator::Frame {
  Timestamp t = 0;   ///< IMU clock: image stamp + td_at_integration
  double td = 0.0;   ///< the time offset its IMU interval was integrated with [s]
  double pose[7] = {0, 0, 0, 0, 0, 0, 1};  ///< [p, q_xyzw] of T_W_B
  double sb[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};  ///< [v_W, b_a, b_g]
  std::unique_ptr<imu::Preintegration> pre;  ///< from the previous window frame to this one
  // For the events (estimator_events.cpp).
  std::uint64_t id = 0;     ///< the estimator's frame counter
  bool entered = false;     ///< a KeyframeEvent Entered went out
  SE3 T_odom_B_published;   ///< pose at the last published solve (odometry frame)
  std::shared_ptr<const frontend::FeatureFrame> features;  ///< as received; only with emit_events

  Eigen::Map<Eigen::Vector3d> p() { return Eigen::Map<Eigen::Vector3d>(pose); }
  Eigen::Map<Eigen::Quaterniond> q() { return Eigen::Map<Eigen::Quaterniond>(pose + 3); }
  Eigen::Map<Eigen::Vector3d> v() { return Eigen::Map<Eigen::Vector3d>(sb); }
  Eigen::Map<Eigen::Vector3d> ba() { return Eigen::Map<Eigen::Vector3d>(sb + 3); }
  Eigen::Map<Eigen::Vector3d> bg() { return Eigen::Map<Eigen::Vector3d>(sb + 6); }
  Eigen::Map<const Eigen::Vector3d> p() const { return Eigen::Map<const Eigen::Vector3d>(pose); }
  Eigen::Map<const Eigen::Quaterniond> q() const { return Eigen::Map<const Eigen::Quaterniond>(pose + 3); }
  Eigen::Map<const Eigen::Vector3d> v() const { return Eigen::Map<const Eigen::Vector3d>(sb); }
  Eigen::Map<const Eigen::Vector3d> ba() const { return Eigen::Map<const Eigen::Vector3d>(sb + 3); }
  Eigen::Map<const Eigen::Vector3d> bg() const { return Eigen::Map<const Eigen::Vector3d>(sb + 6); }
};

}  // namespace dlvins::estimator
