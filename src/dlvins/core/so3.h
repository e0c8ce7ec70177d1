#pragma once
/// \file
/// SO(3) helpers on Eigen: hat/vee, exp/log, left/right Jacobians. Hamilton quaternions, radians.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace dlvins::so3 {

/// Skew-symmetric matrix with hat(a) * b == a.cross(b).
Eigen::Matrix3d hat(const Eigen::Vector3d& w);
/// Inverse of hat (reads the off-diagonal entries, assumes skew symmetry).
Eigen::Vector3d vee(const Eigen::Matrix3d& W);

/// Rotation by angle |w| about axis w/|w| (Rodrigues), as a unit quaternion.
Eigen::Quaterniond expQuat(const Eigen::Vector3d& w);
/// Rotation by angle |w| about axis w/|w| (Rodrigues), as a matrix.
Eigen::Matrix3d exp(const Eigen::Vector3d& w);
/// Rotation vector with angle in [0, pi]; inverse of exp.
Eigen::Vector3d log(const Eigen::Quaterniond& q);
Eigen::Vector3d log(const Eigen::Matrix3d& R);

/// Right Jacobian Jr(w): exp(w + dw) ~= exp(w) * exp(Jr(w) * dw).
Eigen::Matrix3d rightJacobian(const Eigen::Vector3d& w);
/// Inverse of the right Jacobian: log(exp(w) * exp(dw)) ~= w + Jr^-1(w) * dw.
Eigen::Matrix3d rightJacobianInverse(const Eigen::Vector3d& w);
/// Left Jacobian Jl(w) = Jr(-w): exp(w + dw) ~= exp(Jl(w) * dw) * exp(w).
Eigen::Matrix3d leftJacobian(const Eigen::Vector3d& w);
Eigen::Matrix3d leftJacobianInverse(const Eigen::Vector3d& w);

/// Closest rotation matrix (in Frobenius norm) to an approximately orthonormal matrix.
Eigen::Matrix3d orthonormalize(const Eigen::Matrix3d& M);

/// Rotation angle in radians, in [0, pi].
double angle(const Eigen::Quaterniond& q);

}  // namespace dlvins::so3
