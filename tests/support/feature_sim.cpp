#include "support/feature_sim.h"

#include <cmath>

#include <Eigen/Cholesky>

#include "dlvins/sim/sequence_writer.h"

namespace dlvins::testing {
namespace {

sim::Motion handheld(double duration_s) {
  sim::MotionOptions mo;
  mo.preset = "handheld";
  mo.duration_s = duration_s;
  return sim::buildMotion(mo);
}

}  // namespace

FeatureSimulation::FeatureSimulation(const FeatureSimOptions& o)
    : options_(o), rng_(o.seed), motion_(handheld(o.duration_s)) {
  sim::ImuSynthOptions io;
  io.seed = o.seed;
  imu_ = sim::synthesizeImu(motion_.spline, motion_.begin_ns, motion_.end_ns, io);
  cameras_ = sim::builtinCameras("euroc", o.stereo);
  // Landmarks seen from the path: random pixels of cam0 every 0.1 s, 1.5-8 m deep.
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const auto& model = *cameras_[0].model;
  for (Timestamp t = motion_.begin_ns; t <= motion_.end_ns; t += fromSeconds(0.1)) {
    const SE3 T_W_C = motion_.spline.pose(t) * cameras_[0].T_B_C;
    for (int k = 0; k < 80; ++k) {
      Eigen::Vector3d b;
      if (!model.unproject(Eigen::Vector2d(u(rng_) * model.width(), u(rng_) * model.height()), b)) continue;
      points_.push_back(T_W_C * (b / b.z() * (1.5 + 6.5 * u(rng_))));
    }
  }
  used_.assign(points_.size(), false);
  std::mt19937_64 mc(o.seed + 1000);
  std::swap(rng_, mc);
  double sum = 0.0;
  for (int k = 0; k < 20000; ++k) sum += 0.5 * randomCovariance().trace();
  std::swap(rng_, mc);
  rms_sigma_px_ = std::sqrt(sum / 20000.0);
}

Eigen::Matrix2d FeatureSimulation::randomCovariance() {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double major =
      std::exp(std::log(options_.min_sigma_px) + u(rng_) * std::log(options_.max_sigma_px / options_.min_sigma_px));
  const double minor = major / (1.0 + u(rng_) * (options_.max_aspect - 1.0));
  const double angle = M_PI * u(rng_);
  Eigen::Matrix2d R;
  R << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle);
  return R * Eigen::Vector2d(major * major, minor * minor).asDiagonal() * R.transpose();
}

std::vector<Timestamp> FeatureSimulation::frameTimes() const {
  std::vector<Timestamp> out;
  const Timestamp step = fromSeconds(1.0 / options_.frame_rate_hz);
  for (Timestamp t = motion_.begin_ns + fromSeconds(0.1); t + fromSeconds(0.05) < motion_.end_ns; t += step)
    out.push_back(t);
  return out;
}

std::vector<ImuSample> FeatureSimulation::imu(Timestamp from, Timestamp to) const {
  std::vector<ImuSample> out;
  for (const auto& s : imu_.samples)
    if (s.t_ns > from && s.t_ns <= to) out.push_back(s);
  return out;
}

std::optional<Eigen::Vector2d> FeatureSimulation::pixel(std::size_t c, const SE3& T_W_B, std::size_t id) const {
  const Eigen::Vector3d p_C = (T_W_B * cameras_[c].T_B_C).inverse() * points_[id];
  Eigen::Vector2d uv;
  if (p_C.z() < 1.0 || !cameras_[c].model->project(p_C, uv) || !cameras_[c].model->inImage(uv, 8.0))
    return std::nullopt;
  return uv;
}

frontend::FeatureFrame FeatureSimulation::track(Timestamp t, std::uint64_t seq) {
  frontend::FeatureFrame f;
  f.t_ns = t;
  f.seq = seq;
  f.cameras.resize(cameras_.size());
  const SE3 T_W_B = motion_.spline.pose(t);
  std::vector<std::size_t> kept;
  for (std::size_t id : active_)
    if (pixel(0, T_W_B, id)) kept.push_back(id);
  const std::size_t start = std::uniform_int_distribution<std::size_t>(0, points_.size() - 1)(rng_);
  for (std::size_t n = 0; n < points_.size() && kept.size() < 150 && active_.size() < 120; ++n) {
    const std::size_t id = (start + n) % points_.size();
    if (!used_[id] && pixel(0, T_W_B, id)) kept.push_back(id);
  }
  active_ = kept;
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (std::size_t c = 0; c < cameras_.size(); ++c) {
    auto& cf = f.cameras[c];
    std::map<std::uint64_t, Eigen::Vector2d> now;
    for (std::size_t id : active_) {
      used_[id] = true;
      const auto uv = pixel(c, T_W_B, id);
      if (!uv) continue;
      const Eigen::Matrix2d sigma = randomCovariance();
      const Eigen::Matrix2d L = sigma.llt().matrixL();
      const Eigen::Vector2d px = *uv + L * Eigen::Vector2d(gauss(rng_), gauss(rng_));
      Eigen::Vector3d b;
      if (!cameras_[c].model->unproject(px, b) || b.z() <= 0.0) continue;
      const Eigen::Vector2d n = b.head<2>() / b.z();
      const auto before = last_[c].find(id);
      cf.ids.push_back(id);
      cf.keypoints_px.push_back(px);
      cf.bearings.push_back(b.normalized());
      cf.normalized.push_back(n);
      cf.velocities.push_back(before == last_[c].end()
                                  ? Eigen::Vector2d::Zero()
                                  : Eigen::Vector2d((n - before->second) / toSeconds(t - last_t_)));
      cf.scores.push_back(1.0f);
      cf.track_lengths.push_back(1);
      if (options_.attach_covariances)
        cf.covariances.push_back((options_.given_covariance_scale * sigma).cast<float>());
      now[id] = n;
    }
    last_[c] = std::move(now);
  }
  last_t_ = t;
  return f;
}

}  // namespace dlvins::testing
