#include "dlvins/sim/bspline_se3.h"

#include <algorithm>
#include <stdexcept>

#include "dlvins/core/so3.h"

namespace dlvins::sim {
namespace {

/// Pose at t by piecewise interpolation of stamped poses (slerp + linear), clamped at the ends.
SE3 interpolateAt(const std::vector<Timestamp>& stamps, const std::vector<SE3>& poses, Timestamp t) {
  if (t <= stamps.front()) return poses.front();
  if (t >= stamps.back()) return poses.back();
  const auto it = std::upper_bound(stamps.begin(), stamps.end(), t);
  const auto j = static_cast<std::size_t>(it - stamps.begin());
  const double alpha = static_cast<double>(t - stamps[j - 1]) / static_cast<double>(stamps[j] - stamps[j - 1]);
  return interpolateDecoupled(poses[j - 1], poses[j], alpha);
}

}  // namespace

BSplineSE3::BSplineSE3(Timestamp t0_ns, Timestamp dt_ns, std::vector<SE3> control_points)
    : t0_ns_(t0_ns), dt_ns_(dt_ns), control_(std::move(control_points)) {
  if (control_.size() < 4 || dt_ns_ <= 0) throw std::invalid_argument("BSplineSE3 needs >= 4 control points, dt > 0");
}

BSplineSE3 BSplineSE3::fit(const std::vector<Timestamp>& stamps, const std::vector<SE3>& poses, Timestamp dt_ns) {
  const Timestamp t0 = stamps.front();
  const auto intervals = static_cast<std::size_t>((stamps.back() - t0) / dt_ns);
  if (intervals < 4) throw std::invalid_argument("BSplineSE3::fit: poses span fewer than 4 knot intervals");
  // Control point k sits at knot time t0 + (k - 1) dt; points 0 and n-1 lie just outside the span.
  const std::size_t n = intervals + 3;
  std::vector<Timestamp> knot(n);
  std::vector<SE3> target(n);
  for (std::size_t k = 0; k < n; ++k) {
    knot[k] = t0 + (static_cast<Timestamp>(k) - 1) * dt_ns;
    target[k] = interpolateAt(stamps, poses, knot[k]);
  }
  BSplineSE3 spline(t0, dt_ns, target);
  // Fixed-point correction: move each control point by the residual at its knot. The cubic
  // B-spline at a knot is (P[k-1] + 4 P[k] + P[k+1]) / 6, a contraction, so this converges.
  for (int iteration = 0; iteration < 6; ++iteration) {
    std::vector<SE3> corrected = spline.control_;
    for (std::size_t k = 1; k + 1 < n; ++k) {
      const SE3 at = spline.pose(knot[k]);
      const Eigen::Vector3d dp = target[k].translation() - at.translation();
      const Eigen::Vector3d dr = so3::log(at.quaternion().conjugate() * target[k].quaternion());
      corrected[k] = SE3(spline.control_[k].quaternion() * so3::expQuat(dr), spline.control_[k].translation() + dp);
    }
    corrected.front() = SE3(corrected[1].quaternion() * (corrected[2].quaternion().conjugate() * corrected[1].quaternion()),
                            2.0 * corrected[1].translation() - corrected[2].translation());
    corrected.back() = SE3(corrected[n - 2].quaternion() *
                               (corrected[n - 3].quaternion().conjugate() * corrected[n - 2].quaternion()),
                           2.0 * corrected[n - 2].translation() - corrected[n - 3].translation());
    spline.control_ = std::move(corrected);
  }
  return spline;
}

SplineSample BSplineSE3::sample(Timestamp t_ns) const {
  t_ns = std::clamp(t_ns, beginTime(), endTime());
  const Timestamp rel = t_ns - t0_ns_;
  auto i = static_cast<std::size_t>(rel / dt_ns_);
  if (i + 3 >= control_.size()) i = control_.size() - 4;  // t == endTime(): last segment, u = 1
  const double dt = static_cast<double>(dt_ns_) * 1e-9;
  const double u = static_cast<double>(rel - static_cast<Timestamp>(i) * dt_ns_) / static_cast<double>(dt_ns_);
  const double u2 = u * u, u3 = u2 * u;

  // Position: p(u) = sum_k B_k(u) P_{i+k} with the uniform cubic basis.
  const double b[4] = {(1 - 3 * u + 3 * u2 - u3) / 6, (4 - 6 * u2 + 3 * u3) / 6, (1 + 3 * u + 3 * u2 - 3 * u3) / 6,
                       u3 / 6};
  const double db[4] = {(-3 + 6 * u - 3 * u2) / 6, (-12 * u + 9 * u2) / 6, (3 + 6 * u - 9 * u2) / 6, 3 * u2 / 6};
  const double ddb[4] = {(6 - 6 * u) / 6, (-12 + 18 * u) / 6, (6 - 18 * u) / 6, 6 * u / 6};
  SplineSample s;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3d& P = control_[i + static_cast<std::size_t>(k)].translation();
    p += b[k] * P;
    s.v_W += db[k] / dt * P;
    s.a_W += ddb[k] / (dt * dt) * P;
  }

  // Rotation: R = R_i prod_j exp(Bc_j(u) Omega_j), Bc the cumulative basis; body angular velocity
  // accumulates as omega <- A_j^T omega + dBc_j Omega_j and, differentiating that with
  // dA_j/dt = A_j hat(dBc_j Omega_j), body angular acceleration as
  // alpha <- A_j^T alpha + (A_j^T omega) x (dBc_j Omega_j) + ddBc_j Omega_j (Sommer et al. 2020).
  const double bc[3] = {(5 + 3 * u - 3 * u2 + u3) / 6, (1 + 3 * u + 3 * u2 - 2 * u3) / 6, u3 / 6};
  const double dbc[3] = {(3 - 6 * u + 3 * u2) / 6, (3 + 6 * u - 6 * u2) / 6, 3 * u2 / 6};
  const double ddbc[3] = {(-6 + 6 * u) / 6, (6 - 12 * u) / 6, 6 * u / 6};
  Eigen::Quaterniond q = control_[i].quaternion();
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();
  Eigen::Vector3d alpha = Eigen::Vector3d::Zero();
  for (int j = 0; j < 3; ++j) {
    const auto& qa = control_[i + static_cast<std::size_t>(j)].quaternion();
    const auto& qb = control_[i + static_cast<std::size_t>(j) + 1].quaternion();
    const Eigen::Vector3d Omega = so3::log(qa.conjugate() * qb);
    const Eigen::Quaterniond A = so3::expQuat(bc[j] * Omega);
    q = q * A;
    const Eigen::Vector3d omega_step = dbc[j] / dt * Omega;
    alpha = A.conjugate() * alpha + (A.conjugate() * omega).cross(omega_step) + ddbc[j] / (dt * dt) * Omega;
    omega = A.conjugate() * omega + dbc[j] / dt * Omega;
  }
  s.T_W_B = SE3(q, p);
  s.omega_B = omega;
  s.alpha_B = alpha;
  return s;
}

}  // namespace dlvins::sim
