#include "dlvins/imu/preintegration.h"

#include "dlvins/core/so3.h"

namespace dlvins::imu {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using so3::hat;

Preintegration::Preintegration(const ImuSample& first, const Vector3d& ba, const Vector3d& bg,
                               const PreintegrationOptions& options)
    : options_(options), ba_(ba), bg_(bg), samples_{first} {
  // Densities squared; integrate() divides by the step dt. A sample's white noise (variance
  // sigma^2 / dt) enters two consecutive mid-point steps with weight 1/2 each, which the per-step
  // propagation treats as independent: doubling its variance gives the exact sum over the interval
  // (sigma^2 T for the velocity) instead of half of it. Random walks: sigma^2 / dt through V's dt
  // gives sigma^2 dt per step.
  noise_.setZero();
  const auto& n = options_.noise;
  const Matrix3d I = Matrix3d::Identity();
  noise_.block<3, 3>(0, 0) = 2.0 * n.accel_noise_density * n.accel_noise_density * I;
  noise_.block<3, 3>(3, 3) = 2.0 * n.gyro_noise_density * n.gyro_noise_density * I;
  noise_.block<3, 3>(6, 6) = 2.0 * n.accel_noise_density * n.accel_noise_density * I;
  noise_.block<3, 3>(9, 9) = 2.0 * n.gyro_noise_density * n.gyro_noise_density * I;
  noise_.block<3, 3>(12, 12) = n.accel_random_walk * n.accel_random_walk * I;
  noise_.block<3, 3>(15, 15) = n.gyro_random_walk * n.gyro_random_walk * I;
}

void Preintegration::push(const ImuSample& s) {
  integrate(samples_.back(), s);
  samples_.push_back(s);
}

void Preintegration::repropagate(const Vector3d& ba, const Vector3d& bg) {
  ba_ = ba;
  bg_ = bg;
  sum_dt_ = 0.0;
  dp_.setZero();
  dv_.setZero();
  dq_.setIdentity();
  jacobian_.setIdentity();
  covariance_.setZero();
  for (std::size_t k = 1; k < samples_.size(); ++k) integrate(samples_[k - 1], samples_[k]);
}

bool Preintegration::needsRepropagation(const Vector3d& ba, const Vector3d& bg) const {
  return (ba - ba_).norm() > options_.max_accel_bias_change || (bg - bg_).norm() > options_.max_gyro_bias_change;
}

void Preintegration::integrate(const ImuSample& a, const ImuSample& b) {
  const double dt = toSeconds(b.t_ns - a.t_ns);
  if (dt <= 0.0) return;
  const Vector3d acc0 = a.acc - ba_, acc1 = b.acc - ba_;
  const Vector3d w = 0.5 * (a.gyr + b.gyr) - bg_;
  const Quaterniond dq1 = (dq_ * so3::expQuat(w * dt)).normalized();
  const Vector3d a0 = dq_ * acc0;
  const Vector3d a1 = dq1 * acc1;
  const Vector3d acc_mid = 0.5 * (a0 + a1);
  const Vector3d dp1 = dp_ + dv_ * dt + 0.5 * acc_mid * dt * dt;
  const Vector3d dv1 = dv_ + acc_mid * dt;

  // Linearized error dynamics of the mid-point step (VINS-Mono's F and V).
  const Matrix3d R0 = dq_.toRotationMatrix(), R1 = dq1.toRotationMatrix();
  const Matrix3d I = Matrix3d::Identity();
  const Matrix3d Wx = hat(w), A0x = hat(acc0), A1x = hat(acc1);
  const Matrix3d R1A1_Iwdt = R1 * A1x * (I - Wx * dt);
  Matrix15d F = Matrix15d::Zero();
  F.block<3, 3>(kP, kP) = I;
  F.block<3, 3>(kP, kR) = -0.25 * R0 * A0x * dt * dt - 0.25 * R1A1_Iwdt * dt * dt;
  F.block<3, 3>(kP, kV) = I * dt;
  F.block<3, 3>(kP, kBa) = -0.25 * (R0 + R1) * dt * dt;
  F.block<3, 3>(kP, kBg) = 0.25 * R1 * A1x * dt * dt * dt;
  F.block<3, 3>(kR, kR) = I - Wx * dt;
  F.block<3, 3>(kR, kBg) = -I * dt;
  F.block<3, 3>(kV, kR) = -0.5 * R0 * A0x * dt - 0.5 * R1A1_Iwdt * dt;
  F.block<3, 3>(kV, kV) = I;
  F.block<3, 3>(kV, kBa) = -0.5 * (R0 + R1) * dt;
  F.block<3, 3>(kV, kBg) = 0.5 * R1 * A1x * dt * dt;
  F.block<3, 3>(kBa, kBa) = I;
  F.block<3, 3>(kBg, kBg) = I;

  Eigen::Matrix<double, 15, 18> V = Eigen::Matrix<double, 15, 18>::Zero();
  V.block<3, 3>(kP, 0) = 0.25 * R0 * dt * dt;
  V.block<3, 3>(kP, 3) = -0.25 * R1 * A1x * dt * dt * 0.5 * dt;
  V.block<3, 3>(kP, 6) = 0.25 * R1 * dt * dt;
  V.block<3, 3>(kP, 9) = V.block<3, 3>(kP, 3);
  V.block<3, 3>(kR, 3) = 0.5 * I * dt;
  V.block<3, 3>(kR, 9) = 0.5 * I * dt;
  V.block<3, 3>(kV, 0) = 0.5 * R0 * dt;
  V.block<3, 3>(kV, 3) = -0.5 * R1 * A1x * dt * 0.5 * dt;
  V.block<3, 3>(kV, 6) = 0.5 * R1 * dt;
  V.block<3, 3>(kV, 9) = V.block<3, 3>(kV, 3);
  V.block<3, 3>(kBa, 12) = I * dt;
  V.block<3, 3>(kBg, 15) = I * dt;

  const Eigen::Matrix<double, 18, 18> Q = noise_ / dt;
  jacobian_ = F * jacobian_;
  covariance_ = F * covariance_ * F.transpose() + V * Q * V.transpose();

  dp_ = dp1;
  dv_ = dv1;
  dq_ = dq1;
  sum_dt_ += dt;
}

void Preintegration::correctedDeltas(const Vector3d& ba, const Vector3d& bg, Vector3d& dp, Vector3d& dv,
                                     Quaterniond& dq) const {
  const Vector3d dba = ba - ba_, dbg = bg - bg_;
  dp = dp_ + jacobian_.block<3, 3>(kP, kBa) * dba + jacobian_.block<3, 3>(kP, kBg) * dbg;
  dv = dv_ + jacobian_.block<3, 3>(kV, kBa) * dba + jacobian_.block<3, 3>(kV, kBg) * dbg;
  dq = (dq_ * so3::expQuat(jacobian_.block<3, 3>(kR, kBg) * dbg)).normalized();
}

Vector15d Preintegration::residual(const NavState& i, const NavState& j, const Vector3d& g_W) const {
  Vector3d dp, dv;
  Quaterniond dq;
  correctedDeltas(i.ba, i.bg, dp, dv, dq);
  const Quaterniond qi_inv = i.q.conjugate();
  const double T = sum_dt_;
  Vector15d r;
  r.segment<3>(kP) = qi_inv * (j.p - i.p - i.v * T - 0.5 * g_W * T * T) - dp;
  r.segment<3>(kR) = 2.0 * (dq.conjugate() * (qi_inv * j.q)).vec();
  r.segment<3>(kV) = qi_inv * (j.v - i.v - g_W * T) - dv;
  r.segment<3>(kBa) = j.ba - i.ba;
  r.segment<3>(kBg) = j.bg - i.bg;
  return r;
}

}  // namespace dlvins::imu
