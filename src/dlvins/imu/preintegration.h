#pragma once
/// \file
/// IMU preintegration between two keyframes (Forster et al. 2017, in VINS-Mono's discrete form):
/// mid-point integration of the relative motion, 15x15 covariance and bias Jacobians, first-order
/// bias correction, and re-integration when the bias estimate moves far from the linearization.
/// Error-state order everywhere: [dp, dtheta, dv, dba, dbg].

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "dlvins/core/imu_params.h"
#include "dlvins/core/packets.h"

namespace dlvins::imu {

using Matrix15d = Eigen::Matrix<double, 15, 15>;
using Vector15d = Eigen::Matrix<double, 15, 1>;

/// Indices of the blocks of the 15-dimensional error state.
enum Block : int { kP = 0, kR = 3, kV = 6, kBa = 9, kBg = 12 };

struct PreintegrationOptions {
  ImuNoise noise;
  /// Re-integrate when the bias estimate moved further than this from the linearization point
  /// (the first-order correction is then no longer accurate).
  double max_accel_bias_change = 0.1;   ///< [m/s^2]
  double max_gyro_bias_change = 0.01;   ///< [rad/s]
};

/// The navigation state of a keyframe, for residuals.
struct NavState {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  ///< position of B in W [m]
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  ///< R_W_B
  Eigen::Vector3d v = Eigen::Vector3d::Zero();  ///< velocity in W [m/s]
  Eigen::Vector3d ba = Eigen::Vector3d::Zero();
  Eigen::Vector3d bg = Eigen::Vector3d::Zero();
};

class Preintegration {
 public:
  /// Starts at `first` (the sample at, or interpolated to, keyframe i) with the bias estimate.
  Preintegration(const ImuSample& first, const Eigen::Vector3d& ba, const Eigen::Vector3d& bg,
                 const PreintegrationOptions& options = {});

  /// Integrates from the last sample to `s` (mid-point rule).
  void push(const ImuSample& s);
  /// Re-integrates all samples with new biases (resets Jacobian and covariance).
  void repropagate(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg);
  /// Whether (ba, bg) moved beyond the options' thresholds from the linearization biases.
  bool needsRepropagation(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg) const;

  double dt() const { return sum_dt_; }
  Timestamp startTime() const { return samples_.front().t_ns; }
  Timestamp endTime() const { return samples_.back().t_ns; }
  const Eigen::Vector3d& deltaP() const { return dp_; }
  const Eigen::Vector3d& deltaV() const { return dv_; }
  const Eigen::Quaterniond& deltaQ() const { return dq_; }
  const Eigen::Vector3d& linearizedBa() const { return ba_; }
  const Eigen::Vector3d& linearizedBg() const { return bg_; }
  /// d(delta)/d(bias) and the rest of the state transition, accumulated over the interval.
  const Matrix15d& jacobian() const { return jacobian_; }
  /// Covariance of [dp, dtheta, dv, dba, dbg] (bias blocks: random walk over the interval).
  const Matrix15d& covariance() const { return covariance_; }
  const std::vector<ImuSample>& samples() const { return samples_; }

  /// Deltas corrected to first order for biases (ba, bg).
  void correctedDeltas(const Eigen::Vector3d& ba, const Eigen::Vector3d& bg, Eigen::Vector3d& dp, Eigen::Vector3d& dv,
                       Eigen::Quaterniond& dq) const;

  /// Residual between states i and j with world gravity g_W (e.g. (0, 0, -9.81)):
  /// [R_i^T (p_j - p_i - v_i dt - g dt^2 / 2) - dp~, 2 vec(dq~^-1 R_i^T R_j), R_i^T (v_j - v_i - g dt) - dv~,
  ///  ba_j - ba_i, bg_j - bg_i].
  Vector15d residual(const NavState& i, const NavState& j, const Eigen::Vector3d& g_W) const;

 private:
  void integrate(const ImuSample& a, const ImuSample& b);

  PreintegrationOptions options_;
  Eigen::Vector3d ba_, bg_;  // linearization point
  std::vector<ImuSample> samples_;
  double sum_dt_ = 0.0;
  Eigen::Vector3d dp_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d dv_ = Eigen::Vector3d::Zero();
  Eigen::Quaterniond dq_ = Eigen::Quaterniond::Identity();
  Matrix15d jacobian_ = Matrix15d::Identity();
  Matrix15d covariance_ = Matrix15d::Zero();
  Eigen::Matrix<double, 18, 18> noise_;  // discrete: [n_a0, n_g0, n_a1, n_g1, n_ba, n_bg]
};

}  // namespace dlvins::imu
