#include "dlvins/camera/equidistant.h"

#include <cmath>
#include <numbers>

#include "dlvins/camera/parameter_checks.h"

namespace dlvins::camera {
namespace {

const std::vector<double>& checked(int width, int height, const std::vector<double>& p) {
  detail::checkParameters("equidistant", width, height, p, 8, 8, {0, 1}, "fx, fy, cx, cy, k1, k2, k3, k4");
  return p;
}

}  // namespace

Equidistant::Equidistant(int width, int height, const std::vector<double>& parameters)
    : CameraModel(width, height),
      fx_(checked(width, height, parameters)[0]),
      fy_(parameters[1]),
      cx_(parameters[2]),
      cy_(parameters[3]),
      k_{parameters[4], parameters[5], parameters[6], parameters[7]} {
  // d(theta_d)/d(theta) = 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3 + 9 k4 s^4 with s = theta^2.
  const double pi2 = std::numbers::pi * std::numbers::pi;
  const double s = detail::firstNonPositive({1.0, 3.0 * k_[0], 5.0 * k_[1], 7.0 * k_[2], 9.0 * k_[3]}, pi2);
  max_theta_ = s >= pi2 ? std::numbers::pi : std::sqrt(s);
  max_theta_d_ = distortTheta(max_theta_);
}

std::vector<double> Equidistant::parameters() const { return {fx_, fy_, cx_, cy_, k_[0], k_[1], k_[2], k_[3]}; }

double Equidistant::distortTheta(double theta, double* derivative) const {
  const double t2 = theta * theta;
  const double poly = 1.0 + t2 * (k_[0] + t2 * (k_[1] + t2 * (k_[2] + t2 * k_[3])));
  if (derivative) *derivative = 1.0 + t2 * (3.0 * k_[0] + t2 * (5.0 * k_[1] + t2 * (7.0 * k_[2] + t2 * 9.0 * k_[3])));
  return theta * poly;
}

bool Equidistant::project(const Eigen::Vector3d& p_C, Eigen::Vector2d& uv, Eigen::Matrix<double, 2, 3>* J) const {
  if (!p_C.allFinite()) return false;
  const double X = p_C.x();
  const double Y = p_C.y();
  const double Z = p_C.z();
  const double r2 = X * X + Y * Y;
  const double r = std::sqrt(r2);
  const double rho2 = r2 + Z * Z;
  if (!(rho2 > 0.0)) return false;
  // Within 1e-10 rad of the axis theta_d / r == 1 / Z to double precision: use the pinhole limit
  // (also avoids 0 / 0 at r == 0). Directly behind the camera the direction is undefined.
  if (r <= 1e-10 * Z) {
    const double inv_z = 1.0 / Z;
    uv = Eigen::Vector2d(fx_ * X * inv_z + cx_, fy_ * Y * inv_z + cy_);
    if (J) *J << fx_ * inv_z, 0.0, -fx_ * X * inv_z * inv_z, 0.0, fy_ * inv_z, -fy_ * Y * inv_z * inv_z;
    return true;
  }
  if (r <= 1e-10 * std::abs(Z)) return false;
  const double theta = std::atan2(r, Z);
  if (theta > max_theta_) return false;
  double dtheta_d = 0.0;
  const double theta_d = distortTheta(theta, J ? &dtheta_d : nullptr);
  const double s = theta_d / r;  // (x_d, y_d) = s (X, Y)
  uv = Eigen::Vector2d(fx_ * s * X + cx_, fy_ * s * Y + cy_);
  if (J) {
    // d(theta)/d(X, Y) = Z (X, Y) / (r rho^2), d(theta)/dZ = -r / rho^2, d(r)/d(X, Y) = (X, Y) / r.
    // ds/dX = X g with g = (theta_d' Z / rho^2 - theta_d / r) / r^2 (finite as r -> 0).
    const double g = (dtheta_d * Z / rho2 - s) / r2;
    const double dx_dz = -X * dtheta_d / rho2;
    const double dy_dz = -Y * dtheta_d / rho2;
    *J << fx_ * (s + X * X * g), fx_ * X * Y * g, fx_ * dx_dz,  //
        fy_ * X * Y * g, fy_ * (s + Y * Y * g), fy_ * dy_dz;
  }
  return true;
}

bool Equidistant::unproject(const Eigen::Vector2d& uv, Eigen::Vector3d& bearing) const {
  if (!uv.allFinite()) return false;
  const Eigen::Vector2d md((uv.x() - cx_) / fx_, (uv.y() - cy_) / fy_);
  const double theta_d = md.norm();
  if (theta_d < 1e-14) {
    bearing = Eigen::Vector3d(md.x(), md.y(), 1.0).normalized();
    return true;
  }
  if (theta_d > max_theta_d_) return false;
  // theta_d(theta) increases on [0, max_theta]: Newton inside a shrinking bracket, bisecting
  // whenever a Newton step would leave it.
  double lo = 0.0;
  double hi = max_theta_;
  double theta = std::min(theta_d, max_theta_);
  bool converged = false;
  for (int it = 0; it < 100; ++it) {
    double derivative = 0.0;
    const double f = distortTheta(theta, &derivative) - theta_d;
    if (std::abs(f) <= 1e-15 * (1.0 + theta_d)) {
      converged = true;
      break;
    }
    (f > 0.0 ? hi : lo) = theta;
    double next = derivative > 0.0 ? theta - f / derivative : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (hi - lo <= 4.0 * std::numeric_limits<double>::epsilon() * hi) {
      converged = std::abs(f) <= 1e-12 * (1.0 + theta_d);
      break;
    }
    theta = next;
  }
  if (!converged) return false;
  const double scale = std::sin(theta) / theta_d;
  bearing = Eigen::Vector3d(md.x() * scale, md.y() * scale, std::cos(theta));
  bearing.normalize();
  return true;
}

std::unique_ptr<CameraModel> Equidistant::clone() const { return std::make_unique<Equidistant>(*this); }

}  // namespace dlvins::camera
