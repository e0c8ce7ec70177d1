#include "dlvins/init/visual_inertial_alignment.h"

#include <Eigen/Dense>

#include "dlvins/core/so3.h"

namespace dlvins::init {
namespace {

using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;

/// Body pose of each keyframe: R_r_B = R_r_C R_C_B; position up to scale of the camera.
Matrix3d bodyRotation(const VisualFrame& f, const SE3& T_B_C) { return f.T_r_C.rotation() * T_B_C.rotation().transpose(); }

/// Two unit vectors orthogonal to g (a tangent basis of the sphere at g).
Eigen::Matrix<double, 3, 2> tangentBasis(const Vector3d& g) {
  const Vector3d a = g.normalized();
  Vector3d tmp = std::abs(a.x()) < 0.9 ? Vector3d::UnitX() : Vector3d::UnitZ();
  const Vector3d b = (tmp - a * a.dot(tmp)).normalized();
  Eigen::Matrix<double, 3, 2> B;
  B.col(0) = b;
  B.col(1) = a.cross(b);
  return B;
}

}  // namespace

Vector3d estimateGyroBias(const std::vector<VisualFrame>& frames, const SE3& T_B_C) {
  Matrix3d A = Matrix3d::Zero();
  Vector3d b = Vector3d::Zero();
  for (std::size_t k = 0; k + 1 < frames.size(); ++k) {
    const imu::Preintegration& pre = *frames[k].to_next;
    const Eigen::Quaterniond qi(bodyRotation(frames[k], T_B_C)), qj(bodyRotation(frames[k + 1], T_B_C));
    const Matrix3d J = pre.jacobian().block<3, 3>(imu::kR, imu::kBg);
    // log(dq^-1 q_i^-1 q_j) ~= J dbg: the rotation the bias must explain.
    const Vector3d r = so3::log(pre.deltaQ().conjugate() * (qi.conjugate() * qj));
    A += J.transpose() * J;
    b += J.transpose() * r;
  }
  return frames.front().to_next->linearizedBg() + A.ldlt().solve(b);
}

std::optional<AlignmentResult> alignVisualInertial(const std::vector<VisualFrame>& frames, const SE3& T_B_C,
                                                   const AlignmentOptions& options) {
  const auto n = static_cast<int>(frames.size());
  if (n < 3) return std::nullopt;
  const Vector3d t_bc = T_B_C.translation();
  std::vector<Matrix3d> R(static_cast<std::size_t>(n));
  std::vector<Vector3d> p(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    R[static_cast<std::size_t>(k)] = bodyRotation(frames[static_cast<std::size_t>(k)], T_B_C);
    p[static_cast<std::size_t>(k)] = frames[static_cast<std::size_t>(k)].T_r_C.translation();
  }
  // Rows per pair i -> j (body frame i):
  //   R_i^T (s (p_j - p_i) - R_j t_bc + R_i t_bc - v_i dt - g dt^2 / 2) = dp_ij
  //   R_i^T (v_j - v_i - g dt) = dv_ij
  // Unknowns x = [v_0 .. v_{n-1}, g, s] (velocities and gravity in r); g is fixed in magnitude
  // afterwards. `fixed_g` replaces g by g0 + B w with w the unknowns.
  // In the refinement (|g| known) the accelerometer bias is observable from the rotation changes
  // too and joins the unknowns: x = [v.., w(2), b_a(3), s]. Its effect is linear through the
  // preintegration's bias Jacobians.
  const auto solve = [&](const Vector3d* g0, VectorXd& x) {
    const bool with_ba = g0 && options.estimate_accel_bias;
    const int ng = g0 ? 2 : 3;
    const int cols = 3 * n + ng + (with_ba ? 3 : 0) + 1;
    const int prior_rows = with_ba ? 3 : 0;
    MatrixXd A = MatrixXd::Zero(6 * (n - 1) + prior_rows, cols);
    VectorXd b = VectorXd::Zero(6 * (n - 1) + prior_rows);
    const Eigen::Matrix<double, 3, 2> B = g0 ? tangentBasis(*g0) : Eigen::Matrix<double, 3, 2>::Zero();
    for (int i = 0; i + 1 < n; ++i) {
      const int j = i + 1;
      const auto& pre = *frames[static_cast<std::size_t>(i)].to_next;
      const double dt = pre.dt();
      const Matrix3d RiT = R[static_cast<std::size_t>(i)].transpose();
      const int row = 6 * i;
      Matrix3d g_block_p = -0.5 * dt * dt * RiT, g_block_v = -dt * RiT;
      A.block<3, 3>(row, 3 * i) = -dt * RiT;
      A.block<3, 1>(row, cols - 1) = RiT * (p[static_cast<std::size_t>(j)] - p[static_cast<std::size_t>(i)]);
      b.segment<3>(row) = pre.deltaP() + RiT * (R[static_cast<std::size_t>(j)] - R[static_cast<std::size_t>(i)]) * t_bc;
      A.block<3, 3>(row + 3, 3 * i) = -RiT;
      A.block<3, 3>(row + 3, 3 * j) = RiT;
      b.segment<3>(row + 3) = pre.deltaV();
      if (with_ba) {
        A.block<3, 3>(row, 3 * n + ng) = -pre.jacobian().block<3, 3>(imu::kP, imu::kBa);
        A.block<3, 3>(row + 3, 3 * n + ng) = -pre.jacobian().block<3, 3>(imu::kV, imu::kBa);
      }
      if (g0) {
        A.block<3, 2>(row, 3 * n) = g_block_p * B;
        A.block<3, 2>(row + 3, 3 * n) = g_block_v * B;
        b.segment<3>(row) -= g_block_p * *g0;
        b.segment<3>(row + 3) -= g_block_v * *g0;
      } else {
        A.block<3, 3>(row, 3 * n) = g_block_p;
        A.block<3, 3>(row + 3, 3 * n) = g_block_v;
      }
      // Whiten the six rows with the preintegration's [dp, dv] covariance.
      Eigen::Matrix<double, 6, 6> cov;
      const auto& P = pre.covariance();
      cov << P.block<3, 3>(imu::kP, imu::kP), P.block<3, 3>(imu::kP, imu::kV), P.block<3, 3>(imu::kV, imu::kP),
          P.block<3, 3>(imu::kV, imu::kV);
      const Eigen::Matrix<double, 6, 6> W =
          Eigen::LLT<Eigen::Matrix<double, 6, 6>>((cov + 1e-12 * Eigen::Matrix<double, 6, 6>::Identity()).inverse())
              .matrixL()
              .transpose();
      A.middleRows<6>(row) = W * A.middleRows<6>(row);
      b.segment<6>(row) = W * b.segment<6>(row);
    }
    if (with_ba) {
      // Weak prior b_a ~ N(0, sigma^2): keeps the bias put where the motion cannot observe it.
      A.block<3, 3>(6 * (n - 1), 3 * n + ng) = Matrix3d::Identity() / options.accel_bias_prior_sigma;
    }
    x = A.colPivHouseholderQr().solve(b);
    return x.allFinite();
  };

  VectorXd x;
  if (!solve(nullptr, x)) return std::nullopt;
  Vector3d g = x.segment<3>(3 * n);
  if (g.norm() < 1e-6) return std::nullopt;
  g = g.normalized() * options.gravity_magnitude;
  for (int it = 0; it < options.refine_iterations; ++it) {
    if (!solve(&g, x)) return std::nullopt;
    g = (g + tangentBasis(g) * x.segment<2>(3 * n)).normalized() * options.gravity_magnitude;
  }
  AlignmentResult result;
  result.scale = x[x.size() - 1];
  if (!(result.scale > options.min_scale)) return std::nullopt;
  result.gravity_r = g;
  for (int k = 0; k < n; ++k) result.velocities_r.push_back(x.segment<3>(3 * k));
  result.gyro_bias = frames.front().to_next->linearizedBg();
  if (options.estimate_accel_bias) {
    result.accel_bias = frames.front().to_next->linearizedBa() + x.segment<3>(3 * n + 2);
    if (result.accel_bias.norm() > options.max_accel_bias) return std::nullopt;
  }
  return result;
}

Matrix3d gravityAlignedRotation(const Vector3d& gravity_r) {
  // Rotate the measured "down" onto -z with the smallest rotation; yaw is unobservable.
  const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(gravity_r.normalized(), -Vector3d::UnitZ());
  return q.toRotationMatrix();
}

}  // namespace dlvins::init
