#pragma once
/// \file
/// Rigid transform T_A_B (maps points in frame B into frame A) on a unit quaternion + translation.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace dlvins {

using Vector6d = Eigen::Matrix<double, 6, 1>;

class SE3 {
 public:
  SE3() = default;
  SE3(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) : q_(q.normalized()), t_(t) {}
  SE3(const Eigen::Matrix3d& R, const Eigen::Vector3d& t);

  /// From a 4x4 (or 3x4 top block) matrix; the rotation block is re-orthonormalized.
  static SE3 fromMatrix(const Eigen::Matrix4d& T);
  /// Exponential map of the twist [rho; phi] (translation part first).
  static SE3 exp(const Vector6d& xi);

  const Eigen::Quaterniond& quaternion() const { return q_; }
  Eigen::Matrix3d rotation() const { return q_.toRotationMatrix(); }
  const Eigen::Vector3d& translation() const { return t_; }
  Eigen::Vector3d& translation() { return t_; }
  Eigen::Matrix4d matrix() const;

  SE3 inverse() const;
  /// Logarithm [rho; phi], inverse of exp.
  Vector6d log() const;

  SE3 operator*(const SE3& other) const { return {q_ * other.q_, q_ * other.t_ + t_}; }
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return q_ * p + t_; }

 private:
  Eigen::Quaterniond q_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d t_ = Eigen::Vector3d::Zero();
};

/// Geodesic interpolation: a * exp(alpha * log(a^-1 * b)); alpha in [0, 1] goes from a to b.
SE3 interpolate(const SE3& a, const SE3& b, double alpha);

/// Rotation slerp with linear translation, the usual pose interpolation between close stamps.
SE3 interpolateDecoupled(const SE3& a, const SE3& b, double alpha);

}  // namespace dlvins
