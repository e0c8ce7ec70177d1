#include "dlvins/camera/mei.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "dlvins/camera/parameter_checks.h"

namespace dlvins::camera {
namespace {

const std::vector<double>& checked(int width, int height, const std::vector<double>& p) {
  detail::checkParameters("mei", width, height, p, 9, 9, {1, 2}, "xi, fx, fy, cx, cy, k1, k2, p1, p2");
  if (p[0] < 0.0) throw InputError(fmt::format("mei: xi must be >= 0, got {}", p[0]), {"", 0, "parameters"});
  return p;
}

}  // namespace

Mei::Mei(int width, int height, const std::vector<double>& parameters)
    : CameraModel(width, height),
      xi_(checked(width, height, parameters)[0]),
      fx_(parameters[1]),
      fy_(parameters[2]),
      cx_(parameters[3]),
      cy_(parameters[4]),
      distortion_(parameters[5], parameters[6], parameters[7], parameters[8], 0.0),
      min_z_s_(-std::min(xi_, xi_ > 0.0 ? 1.0 / xi_ : 0.0)) {}

std::vector<double> Mei::parameters() const {
  return {xi_, fx_, fy_, cx_, cy_, distortion_.k1(), distortion_.k2(), distortion_.p1(), distortion_.p2()};
}

bool Mei::project(const Eigen::Vector3d& p_C, Eigen::Vector2d& uv, Eigen::Matrix<double, 2, 3>* J) const {
  if (!p_C.allFinite()) return false;
  const double rho = p_C.norm();
  if (!(rho > 0.0)) return false;
  const double X = p_C.x();
  const double Y = p_C.y();
  const double Z = p_C.z();
  // z_s > -min(xi, 1/xi); for xi <= 1 this is the documented z + xi |p| > 0.
  if (!(Z > min_z_s_ * rho)) return false;
  const double d = Z + xi_ * rho;
  if (!(d > 0.0)) return false;
  const double inv_d = 1.0 / d;
  const Eigen::Vector2d m(X * inv_d, Y * inv_d);
  if (!distortion_.inDomain(m)) return false;
  Eigen::Matrix2d J_dist;
  const Eigen::Vector2d md = distortion_.distort(m, J ? &J_dist : nullptr);
  uv = Eigen::Vector2d(fx_ * md.x() + cx_, fy_ * md.y() + cy_);
  if (J) {
    // m = (X, Y) / d with d = Z + xi rho: dd/dp = xi p / rho + (0, 0, 1).
    const Eigen::Vector3d dd = xi_ / rho * p_C + Eigen::Vector3d::UnitZ();
    Eigen::Matrix<double, 2, 3> J_m;
    J_m << inv_d, 0.0, 0.0, 0.0, inv_d, 0.0;
    J_m.row(0) -= m.x() * inv_d * dd.transpose();
    J_m.row(1) -= m.y() * inv_d * dd.transpose();
    *J = Eigen::Vector2d(fx_, fy_).asDiagonal() * (J_dist * J_m);
  }
  return true;
}

bool Mei::unproject(const Eigen::Vector2d& uv, Eigen::Vector3d& bearing) const {
  if (!uv.allFinite()) return false;
  const Eigen::Vector2d md((uv.x() - cx_) / fx_, (uv.y() - cy_) / fy_);
  Eigen::Vector2d m;
  if (!distortion_.undistort(md, m)) return false;
  // Intersect the ray from (0, 0, -xi) through (m, 0) with the unit sphere, taking the front
  // root: p_s = (lambda m, lambda - xi), lambda = (xi + sqrt(1 + (1 - xi^2) r2)) / (1 + r2).
  const double r2 = m.squaredNorm();
  const double disc = 1.0 + (1.0 - xi_ * xi_) * r2;
  if (!(disc > 0.0)) return false;  // xi > 1 and |m|^2 >= 1 / (xi^2 - 1): beyond the fold
  const double lambda = (xi_ + std::sqrt(disc)) / (1.0 + r2);
  bearing = Eigen::Vector3d(lambda * m.x(), lambda * m.y(), lambda - xi_);
  if (!(bearing.z() > min_z_s_ * bearing.norm())) return false;
  bearing.normalize();
  return true;
}

std::unique_ptr<CameraModel> Mei::clone() const { return std::make_unique<Mei>(*this); }

}  // namespace dlvins::camera
