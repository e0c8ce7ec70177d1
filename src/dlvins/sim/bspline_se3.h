#pragma once
/// \file
/// Uniform cubic B-spline on SO(3) x R^3 (split representation): a cumulative B-spline for the
/// rotation (Kim et al. 1995; derivatives as in Sommer et al. 2020) and an ordinary cubic B-spline
/// for the position. C2-continuous, with analytic angular velocity, angular acceleration and linear
/// acceleration, so the IMU signal is exactly the derivative of the ground-truth trajectory.

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "dlvins/core/se3.h"
#include "dlvins/core/timestamp.h"

namespace dlvins::sim {

/// Pose and derivatives of the body B in the world W at one instant.
struct SplineSample {
  SE3 T_W_B;
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();      ///< linear velocity in W [m/s]
  Eigen::Vector3d a_W = Eigen::Vector3d::Zero();      ///< linear acceleration in W [m/s^2]
  Eigen::Vector3d omega_B = Eigen::Vector3d::Zero();  ///< angular velocity in B [rad/s]
  /// Angular acceleration in B, d(omega_B)/dt [rad/s^2] (the same vector in W is R_W_B alpha_B).
  Eigen::Vector3d alpha_B = Eigen::Vector3d::Zero();
};

class BSplineSE3 {
 public:
  /// Knot spacing `dt_ns`; control point k belongs to time t0_ns + (k - 1) * dt_ns, and the spline
  /// is defined on [t0_ns, t0_ns + (n - 3) * dt_ns] for n control points (n >= 4).
  BSplineSE3(Timestamp t0_ns, Timestamp dt_ns, std::vector<SE3> control_points);

  /// Fits a spline to stamped poses (at least 4 knot intervals long): control points start at the
  /// poses interpolated at the knots and are corrected a few times so the spline passes close to
  /// the poses (a plain approximating B-spline would shrink curves). The spline covers
  /// [stamps.front(), stamps.back()] rounded inward to whole knots.
  static BSplineSE3 fit(const std::vector<Timestamp>& stamps, const std::vector<SE3>& poses, Timestamp dt_ns);

  Timestamp beginTime() const { return t0_ns_; }
  Timestamp endTime() const { return t0_ns_ + static_cast<Timestamp>(control_.size() - 3) * dt_ns_; }
  Timestamp knotSpacing() const { return dt_ns_; }
  const std::vector<SE3>& controlPoints() const { return control_; }

  /// Pose and derivatives at t (clamped to [beginTime(), endTime()]).
  SplineSample sample(Timestamp t_ns) const;
  SE3 pose(Timestamp t_ns) const { return sample(t_ns).T_W_B; }

 private:
  Timestamp t0_ns_;
  Timestamp dt_ns_;
  std::vector<SE3> control_;
};

}  // namespace dlvins::sim
