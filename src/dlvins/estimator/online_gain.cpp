#include "dlvins/estimator/online_gain.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace dlvins::estimator {

std::optional<double> pointChi2(const PointObservations& o, Eigen::Vector3d& p_W) {
  const std::size_t n = o.xy.size();
  if (n < 3 || o.T_W_C.size() != n || o.sigma_n.size() != n) return std::nullopt;
  std::vector<Eigen::Matrix2d> info(n);
  for (std::size_t k = 0; k < n; ++k) info[k] = o.sigma_n[k].inverse();
  const auto evaluate = [&](const Eigen::Vector3d& p, Eigen::Matrix3d* H, Eigen::Vector3d* g) -> std::optional<double> {
    double chi2 = 0.0;
    if (H) H->setZero(), g->setZero();
    for (std::size_t k = 0; k < n; ++k) {
      const SE3 T_C_W = o.T_W_C[k].inverse();
      const Eigen::Vector3d p_C = T_C_W * p;
      if (p_C.z() <= 1e-6) return std::nullopt;
      const Eigen::Vector2d r = p_C.head<2>() / p_C.z() - o.xy[k];
      chi2 += r.dot(info[k] * r);
      if (!H) continue;
      Eigen::Matrix<double, 2, 3> d;
      d << 1.0 / p_C.z(), 0.0, -p_C.x() / (p_C.z() * p_C.z()), 0.0, 1.0 / p_C.z(), -p_C.y() / (p_C.z() * p_C.z());
      const Eigen::Matrix<double, 2, 3> J = d * T_C_W.rotation();
      *H += J.transpose() * info[k] * J;
      *g += J.transpose() * info[k] * r;
    }
    return chi2;
  };
  auto chi2 = evaluate(p_W, nullptr, nullptr);
  if (!chi2) return std::nullopt;
  for (int it = 0; it < 8; ++it) {
    Eigen::Matrix3d H;
    Eigen::Vector3d g;
    evaluate(p_W, &H, &g);
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(H);
    if (ldlt.info() != Eigen::Success) break;
    const Eigen::Vector3d step = -ldlt.solve(g);
    if (!step.allFinite()) break;
    const Eigen::Vector3d candidate = p_W + step;
    const auto next = evaluate(candidate, nullptr, nullptr);
    if (!next || *next > *chi2) break;  // Gauss-Newton from the solve's point: a failed step ends it
    const bool converged = *chi2 - *next < 1e-10 * (1.0 + *chi2);
    p_W = candidate;
    chi2 = next;
    if (converged) break;
  }
  return chi2;
}

void OnlineGain::update(double chi2, double redundancy) {
  if (!(redundancy >= 10.0) || !(chi2 > 0.0) || !std::isfinite(chi2)) return;
  last_ = redundancy / chi2;
  const double a = options_.covariance_gain_smoothing;
  const double lo = options_.covariance_gain / options_.covariance_gain_max_ratio;
  const double hi = options_.covariance_gain * options_.covariance_gain_max_ratio;
  lambda_ = std::clamp(std::exp((1.0 - a) * std::log(lambda_) + a * std::log(*last_)), lo, hi);
}

}  // namespace dlvins::estimator
