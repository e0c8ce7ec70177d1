#pragma once
/// \file
/// Manifold of a pose parameter block [p_x, p_y, p_z, q_x, q_y, q_z, q_w] (Eigen's quaternion
/// storage order): Plus(x, [dp, dtheta]) = [p + dp, q * Exp(dtheta)] (right perturbation).
/// Factors derive their Jacobians w.r.t. the tangent [dp, dtheta] and lift them to the ambient
/// 7 columns with localToAmbient(), which satisfies J_ambient * PlusJacobian = J_tangent exactly;
/// PlusJacobian is the true derivative, so Ceres's GradientChecker can verify the factors.

#include <ceres/manifold.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace dlvins::estimator {

class PoseManifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 7; }
  int TangentSize() const override { return 6; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

/// Writes T into a pose block [p, q_xyzw].
inline void writePoseBlock(double* block, const Eigen::Quaterniond& q, const Eigen::Vector3d& p) {
  Eigen::Map<Eigen::Vector3d> pb(block);
  Eigen::Map<Eigen::Quaterniond> qb(block + 3);
  pb = p;
  qb = q.normalized();
}

/// d(q * Exp(dtheta)) / d(dtheta) at 0, rows in [x, y, z, w] order: 0.5 [w I + [v]x; -v^T].
Eigen::Matrix<double, 4, 3> quaternionPlusJacobian(const Eigen::Quaterniond& q);

/// Writes the row-major (rows x 7) ambient Jacobian of a pose block from its tangent Jacobian
/// (rows x 6): position columns unchanged, rotation columns J_theta * pinv(quaternionPlusJacobian).
template <int Rows>
void localToAmbient(const Eigen::Matrix<double, Rows, 6>& J_tangent, const Eigen::Quaterniond& q, double* out) {
  Eigen::Map<Eigen::Matrix<double, Rows, 7, Eigen::RowMajor>> J(out);
  J.template leftCols<3>() = J_tangent.template leftCols<3>();
  // The columns of the plus Jacobian are orthogonal with norm 1/2: its pseudo-inverse is 4 P^T.
  J.template rightCols<4>() = 4.0 * J_tangent.template rightCols<3>() * quaternionPlusJacobian(q).transpose();
}

}  // namespace dlvins::estimator
