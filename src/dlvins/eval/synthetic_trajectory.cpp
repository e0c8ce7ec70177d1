#include "dlvins/eval/synthetic_trajectory.h"

#include <cmath>
#include <numbers>
#include <random>

#include "dlvins/core/so3.h"

namespace dlvins::eval {

io::Trajectory makeFigureEight(double duration_s, double rate_hz, Timestamp t0_ns) {
  io::Trajectory traj;
  traj.states.emplace();
  const auto n = static_cast<std::size_t>(std::floor(duration_s * rate_hz)) + 1;
  const double w = 2.0 * std::numbers::pi / 20.0;  // one figure eight every 20 s
  const double ax = 4.0, ay = 2.0, az = 0.3;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / rate_hz;
    const Eigen::Vector3d p(ax * std::sin(w * t), ay * std::sin(2.0 * w * t), 1.5 + az * std::sin(3.0 * w * t));
    const Eigen::Vector3d v(ax * w * std::cos(w * t), 2.0 * ay * w * std::cos(2.0 * w * t),
                            3.0 * az * w * std::cos(3.0 * w * t));
    const double yaw = std::atan2(v.y(), v.x());
    const double roll = 0.1 * std::sin(0.7 * t), pitch = 0.08 * std::cos(0.5 * t);
    const Eigen::Quaterniond q = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
    traj.stamps.push_back(t0_ns + static_cast<Timestamp>(std::llround(t * 1e9)));
    traj.poses.emplace_back(q, p);
    traj.states->velocity.push_back(v);
    traj.states->gyro_bias.emplace_back(Eigen::Vector3d::Zero());
    traj.states->accel_bias.emplace_back(Eigen::Vector3d::Zero());
  }
  traj.source = "figure-eight";
  return traj;
}

io::Trajectory perturbEstimate(const io::Trajectory& gt, const EstimatePerturbation& o) {
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  io::Trajectory est;
  est.source = "perturbed";
  const double gt_rate = gt.size() > 1 ? 1e9 / static_cast<double>(gt.stamps[1] - gt.stamps[0]) : 1.0;
  const auto step = static_cast<std::size_t>(std::max(1.0, std::round(gt_rate / o.rate_hz)));
  Eigen::Vector3d drift = Eigen::Vector3d::Zero();
  double yaw = 0.0;
  const double dt = static_cast<double>(step) / gt_rate;
  for (std::size_t i = 0; i < gt.size(); i += step) {
    const Eigen::Vector3d step_noise(normal(rng), normal(rng), normal(rng));
    drift += o.drift_m_per_sqrt_s * std::sqrt(dt) * step_noise;
    yaw += o.yaw_drift_rad_per_s * dt;
    const Eigen::Matrix3d Rz = so3::exp(Eigen::Vector3d(0.0, 0.0, yaw));
    const Eigen::Vector3d white(normal(rng), normal(rng), normal(rng));
    const SE3& T = gt.poses[i];
    const Eigen::Vector3d p_drifted = Rz * T.translation() + drift + o.position_noise_m * white;
    const SE3 drifted(Rz * T.rotation(), p_drifted);
    // Express in the estimate's frame: p_est = R^T (p - t) / s, the inverse of the similarity.
    const Eigen::Matrix3d Rt = o.frame.R.transpose();
    est.stamps.push_back(gt.stamps[i] + static_cast<Timestamp>(std::llround(o.time_offset_s * 1e9)));
    est.poses.emplace_back(Rt * drifted.rotation(), Rt * (drifted.translation() - o.frame.t) / o.frame.scale);
  }
  return est;
}

}  // namespace dlvins::eval
