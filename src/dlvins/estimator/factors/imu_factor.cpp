#include "dlvins/estimator/factors/imu_factor.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include "dlvins/core/so3.h"
#include "dlvins/estimator/pose_manifold.h"

namespace dlvins::estimator {
namespace {

using Eigen::Matrix3d;
using Eigen::Matrix4d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using imu::kBa;
using imu::kBg;
using imu::kP;
using imu::kR;
using imu::kV;

/// Left / right quaternion product matrices in [w, x, y, z] order: q * p = Qleft(q) p = Qright(p) q.
Matrix4d qLeft(const Quaterniond& q) {
  Matrix4d m;
  m(0, 0) = q.w();
  m.block<1, 3>(0, 1) = -q.vec().transpose();
  m.block<3, 1>(1, 0) = q.vec();
  m.block<3, 3>(1, 1) = q.w() * Matrix3d::Identity() + so3::hat(q.vec());
  return m;
}

Matrix4d qRight(const Quaterniond& q) {
  Matrix4d m;
  m(0, 0) = q.w();
  m.block<1, 3>(0, 1) = -q.vec().transpose();
  m.block<3, 1>(1, 0) = q.vec();
  m.block<3, 3>(1, 1) = q.w() * Matrix3d::Identity() - so3::hat(q.vec());
  return m;
}

}  // namespace

ImuFactor::ImuFactor(const imu::Preintegration* preintegration, const Vector3d& g_W)
    : pre_(preintegration), g_W_(g_W) {
  const imu::Matrix15d info = pre_->covariance().inverse();
  sqrt_info_ = Eigen::LLT<imu::Matrix15d>(info).matrixL().transpose();
}

bool ImuFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  imu::NavState i, j;
  i.p = Eigen::Map<const Vector3d>(parameters[0]);
  i.q = Eigen::Map<const Quaterniond>(parameters[0] + 3);
  i.v = Eigen::Map<const Vector3d>(parameters[1]);
  i.ba = Eigen::Map<const Vector3d>(parameters[1] + 3);
  i.bg = Eigen::Map<const Vector3d>(parameters[1] + 6);
  j.p = Eigen::Map<const Vector3d>(parameters[2]);
  j.q = Eigen::Map<const Quaterniond>(parameters[2] + 3);
  j.v = Eigen::Map<const Vector3d>(parameters[3]);
  j.ba = Eigen::Map<const Vector3d>(parameters[3] + 3);
  j.bg = Eigen::Map<const Vector3d>(parameters[3] + 6);

  const imu::Matrix15d& sqrt_info = sqrt_info_;
  Eigen::Map<imu::Vector15d> r(residuals);
  r = sqrt_info * pre_->residual(i, j, g_W_);
  if (!jacobians) return true;

  const double T = pre_->dt();
  const imu::Matrix15d& J = pre_->jacobian();
  const Matrix3d dp_dba = J.block<3, 3>(kP, kBa), dp_dbg = J.block<3, 3>(kP, kBg);
  const Matrix3d dq_dbg = J.block<3, 3>(kR, kBg);
  const Matrix3d dv_dba = J.block<3, 3>(kV, kBa), dv_dbg = J.block<3, 3>(kV, kBg);
  Vector3d dp_c, dv_c;
  Quaterniond dq_c;
  pre_->correctedDeltas(i.ba, i.bg, dp_c, dv_c, dq_c);
  const Matrix3d Ri_T = i.q.toRotationMatrix().transpose();
  const Quaterniond qi_inv = i.q.conjugate(), qj_inv = j.q.conjugate();

  if (jacobians[0]) {
    Eigen::Matrix<double, 15, 6> Jp = Eigen::Matrix<double, 15, 6>::Zero();
    Jp.block<3, 3>(kP, 0) = -Ri_T;
    Jp.block<3, 3>(kP, 3) = so3::hat(qi_inv * (j.p - i.p - i.v * T - 0.5 * g_W_ * T * T));
    Jp.block<3, 3>(kR, 3) = -(qLeft(qj_inv * i.q) * qRight(dq_c)).bottomRightCorner<3, 3>();
    Jp.block<3, 3>(kV, 3) = so3::hat(qi_inv * (j.v - i.v - g_W_ * T));
    localToAmbient<15>(sqrt_info * Jp, i.q, jacobians[0]);
  }
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 15, 9, Eigen::RowMajor>> Js(jacobians[1]);
    Js.setZero();
    Js.block<3, 3>(kP, 0) = -Ri_T * T;
    Js.block<3, 3>(kP, 3) = -dp_dba;
    Js.block<3, 3>(kP, 6) = -dp_dbg;
    // Exact derivative of the first-order bias correction dq * Exp(dq_dbg dbg), not VINS's
    // approximation at dbg = 0: -Qright(dq~^-1 R_i^T R_j) Jr(dq_dbg dbg) dq_dbg.
    const Vector3d phi = dq_dbg * (i.bg - pre_->linearizedBg());
    Js.block<3, 3>(kR, 6) =
        -qRight(dq_c.conjugate() * qi_inv * j.q).bottomRightCorner<3, 3>() * so3::rightJacobian(phi) * dq_dbg;
    Js.block<3, 3>(kV, 0) = -Ri_T;
    Js.block<3, 3>(kV, 3) = -dv_dba;
    Js.block<3, 3>(kV, 6) = -dv_dbg;
    Js.block<3, 3>(kBa, 3) = -Matrix3d::Identity();
    Js.block<3, 3>(kBg, 6) = -Matrix3d::Identity();
    Js = sqrt_info * Js;
  }
  if (jacobians[2]) {
    Eigen::Matrix<double, 15, 6> Jp = Eigen::Matrix<double, 15, 6>::Zero();
    Jp.block<3, 3>(kP, 0) = Ri_T;
    Jp.block<3, 3>(kR, 3) = qLeft(dq_c.conjugate() * qi_inv * j.q).bottomRightCorner<3, 3>();
    localToAmbient<15>(sqrt_info * Jp, j.q, jacobians[2]);
  }
  if (jacobians[3]) {
    Eigen::Map<Eigen::Matrix<double, 15, 9, Eigen::RowMajor>> Js(jacobians[3]);
    Js.setZero();
    Js.block<3, 3>(kV, 0) = Ri_T;
    Js.block<3, 3>(kBa, 3) = Matrix3d::Identity();
    Js.block<3, 3>(kBg, 6) = Matrix3d::Identity();
    Js = sqrt_info * Js;
  }
  return true;
}

}  // namespace dlvins::estimator
