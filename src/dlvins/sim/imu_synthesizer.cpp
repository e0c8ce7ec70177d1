#include "dlvins/sim/imu_synthesizer.h"

#include <cmath>
#include <random>

namespace dlvins::sim {

ImuSequence synthesizeImu(const BSplineSE3& spline, Timestamp begin_ns, Timestamp end_ns, const ImuSynthOptions& o,
                          const SE3& T_B_I) {
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const auto gauss = [&] { return Eigen::Vector3d(normal(rng), normal(rng), normal(rng)); };
  const double dt = 1.0 / o.rate_hz;
  const Timestamp step = fromSeconds(dt);
  const double scale = o.noise_free ? 0.0 : 1.0;
  const double sigma_g = scale * o.noise.gyro_noise_density / std::sqrt(dt);
  const double sigma_a = scale * o.noise.accel_noise_density / std::sqrt(dt);
  const double walk_g = scale * o.noise.gyro_random_walk * std::sqrt(dt);
  const double walk_a = scale * o.noise.accel_random_walk * std::sqrt(dt);
  Eigen::Vector3d bg = scale * o.initial_gyro_bias_sigma * gauss();
  Eigen::Vector3d ba = scale * o.initial_accel_bias_sigma * gauss();
  const Eigen::Vector3d g_W(0.0, 0.0, -o.gravity);
  // Identity is tested exactly and skipped, so the default output keeps its bits (rotating by an
  // identity quaternion could still turn a -0.0 into 0.0).
  const bool rotated = !T_B_I.quaternion().vec().isZero(0.0);
  const bool offset = !T_B_I.translation().isZero(0.0);
  const Eigen::Quaterniond q_I_B = T_B_I.quaternion().conjugate();
  const Eigen::Vector3d& t_B_I = T_B_I.translation();

  ImuSequence out;
  for (Timestamp t = begin_ns; t <= end_ns; t += step) {
    const SplineSample s = spline.sample(t);
    ImuSample m;
    m.t_ns = t;
    // Kinematic signal in B first (angular velocity, specific force of the IMU origin), then in I.
    Eigen::Vector3d w = s.omega_B;
    Eigen::Vector3d f = s.T_W_B.quaternion().conjugate() * (s.a_W - g_W);
    if (offset) f += s.alpha_B.cross(t_B_I) + s.omega_B.cross(s.omega_B.cross(t_B_I));
    if (rotated) {
      w = q_I_B * w;
      f = q_I_B * f;
    }
    m.gyr = w + bg + sigma_g * gauss();
    m.acc = f + ba + sigma_a * gauss();
    out.samples.push_back(m);
    out.gyro_bias.push_back(bg);
    out.accel_bias.push_back(ba);
    bg += walk_g * gauss();
    ba += walk_a * gauss();
  }
  return out;
}

}  // namespace dlvins::sim
