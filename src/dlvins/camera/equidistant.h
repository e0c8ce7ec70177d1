#pragma once
/// \file
/// Equidistant / Kannala-Brandt KB4 fisheye model, as in OpenCV's cv::fisheye, Kalibr's
/// "pinhole" + "equidistant" and TUM-VI's calibrations.

#include <memory>
#include <string_view>
#include <vector>

#include "dlvins/camera/camera_model.h"

namespace dlvins::camera {

/// theta = atan2(sqrt(X^2 + Y^2), Z), theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6
/// + k4 theta^8), u = fx theta_d X / r + cx, v = fy theta_d Y / r + cy. Valid for theta up to
/// maxTheta(), where theta_d(theta) stops increasing (or pi), so fields of view beyond 180 degrees
/// work when the polynomial allows them.
class Equidistant final : public CameraModel {
 public:
  /// `parameters` = fx, fy, cx, cy, k1, k2, k3, k4 (pixels; coefficients dimensionless).
  /// Throws InputError (field "parameters") on a wrong count, non-finite values or a focal <= 0.
  Equidistant(int width, int height, const std::vector<double>& parameters);

  std::string_view modelName() const override { return "equidistant"; }
  /// fx, fy, cx, cy, k1, k2, k3, k4.
  std::vector<double> parameters() const override;
  bool project(const Eigen::Vector3d& p_C, Eigen::Vector2d& uv,
               Eigen::Matrix<double, 2, 3>* J = nullptr) const override;
  bool unproject(const Eigen::Vector2d& uv, Eigen::Vector3d& bearing) const override;
  std::unique_ptr<CameraModel> clone() const override;

  /// Largest angle from the optical axis (radians, <= pi) the model images: where
  /// d(theta_d)/d(theta) first reaches 0, or pi.
  double maxTheta() const { return max_theta_; }

 private:
  /// theta_d(theta) and, with `derivative`, d(theta_d)/d(theta).
  double distortTheta(double theta, double* derivative = nullptr) const;

  double fx_;
  double fy_;
  double cx_;
  double cy_;
  double k_[4];
  double max_theta_;
  double max_theta_d_;
};

}  // namespace dlvins::camera
