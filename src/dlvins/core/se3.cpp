#include "dlvins/core/se3.h"

#include "dlvins/core/so3.h"

namespace dlvins {
namespace {

/// V(phi) = Jl(phi): maps rho to the translation of exp([rho; phi]).
Eigen::Matrix3d leftJ(const Eigen::Vector3d& phi) { return so3::leftJacobian(phi); }

}  // namespace

SE3::SE3(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) : q_(Eigen::Quaterniond(R).normalized()), t_(t) {}

SE3 SE3::fromMatrix(const Eigen::Matrix4d& T) {
  return {so3::orthonormalize(T.topLeftCorner<3, 3>()), Eigen::Vector3d(T.topRightCorner<3, 1>())};
}

SE3 SE3::exp(const Vector6d& xi) {
  const Eigen::Vector3d rho = xi.head<3>();
  const Eigen::Vector3d phi = xi.tail<3>();
  return {so3::expQuat(phi), leftJ(phi) * rho};
}

Eigen::Matrix4d SE3::matrix() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = rotation();
  T.topRightCorner<3, 1>() = t_;
  return T;
}

SE3 SE3::inverse() const {
  const Eigen::Quaterniond qi = q_.conjugate();
  return {qi, -(qi * t_)};
}

Vector6d SE3::log() const {
  const Eigen::Vector3d phi = so3::log(q_);
  Vector6d xi;
  xi.head<3>() = so3::leftJacobianInverse(phi) * t_;
  xi.tail<3>() = phi;
  return xi;
}

SE3 interpolate(const SE3& a, const SE3& b, double alpha) {
  return a * SE3::exp(alpha * (a.inverse() * b).log());
}

SE3 interpolateDecoupled(const SE3& a, const SE3& b, double alpha) {
  return {a.quaternion().slerp(alpha, b.quaternion()),
          (1.0 - alpha) * a.translation() + alpha * b.translation()};
}

}  // namespace dlvins
