#include "dlvins/camera/pinhole_radtan.h"

#include <cmath>

#include "dlvins/camera/parameter_checks.h"

namespace dlvins::camera {
namespace {

const std::vector<double>& checked(int width, int height, const std::vector<double>& p) {
  detail::checkParameters("pinhole-radtan", width, height, p, 8, 9, {0, 1}, "fx, fy, cx, cy, k1, k2, p1, p2 [, k3]");
  return p;
}

}  // namespace

PinholeRadtan::PinholeRadtan(int width, int height, const std::vector<double>& parameters)
    : CameraModel(width, height),
      fx_(checked(width, height, parameters)[0]),
      fy_(parameters[1]),
      cx_(parameters[2]),
      cy_(parameters[3]),
      distortion_(parameters[4], parameters[5], parameters[6], parameters[7],
                  parameters.size() > 8 ? parameters[8] : 0.0) {}

std::vector<double> PinholeRadtan::parameters() const {
  std::vector<double> p{fx_, fy_, cx_, cy_, distortion_.k1(), distortion_.k2(), distortion_.p1(), distortion_.p2()};
  if (distortion_.k3() != 0.0) p.push_back(distortion_.k3());
  return p;
}

bool PinholeRadtan::project(const Eigen::Vector3d& p_C, Eigen::Vector2d& uv, Eigen::Matrix<double, 2, 3>* J) const {
  if (!p_C.allFinite() || !(p_C.z() > 0.0)) return false;
  const double inv_z = 1.0 / p_C.z();
  const Eigen::Vector2d m(p_C.x() * inv_z, p_C.y() * inv_z);
  if (!distortion_.inDomain(m)) return false;
  Eigen::Matrix2d J_dist;
  const Eigen::Vector2d md = distortion_.distort(m, J ? &J_dist : nullptr);
  uv = Eigen::Vector2d(fx_ * md.x() + cx_, fy_ * md.y() + cy_);
  if (J) {
    Eigen::Matrix<double, 2, 3> J_m;  // d(X/Z, Y/Z) / d(X, Y, Z)
    J_m << inv_z, 0.0, -m.x() * inv_z, 0.0, inv_z, -m.y() * inv_z;
    *J = Eigen::Vector2d(fx_, fy_).asDiagonal() * (J_dist * J_m);
  }
  return true;
}

bool PinholeRadtan::unproject(const Eigen::Vector2d& uv, Eigen::Vector3d& bearing) const {
  if (!uv.allFinite()) return false;
  const Eigen::Vector2d md((uv.x() - cx_) / fx_, (uv.y() - cy_) / fy_);
  Eigen::Vector2d m;
  if (!distortion_.undistort(md, m)) return false;
  bearing = Eigen::Vector3d(m.x(), m.y(), 1.0).normalized();
  return true;
}

std::unique_ptr<CameraModel> PinholeRadtan::clone() const { return std::make_unique<PinholeRadtan>(*this); }

}  // namespace dlvins::camera
