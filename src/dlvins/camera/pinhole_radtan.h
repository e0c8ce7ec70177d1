#pragma once
/// \file
/// Pinhole camera with radial-tangential distortion (EuRoC / Kalibr "pinhole" + "radtan", OpenCV's
/// default model with k1 k2 p1 p2 [k3]).

#include <memory>
#include <string_view>
#include <vector>

#include "dlvins/camera/camera_model.h"
#include "dlvins/camera/radtan_distortion.h"

namespace dlvins::camera {

/// u = fx * x_d + cx, v = fy * y_d + cy, with (x_d, y_d) the radial-tangential distortion of
/// (X/Z, Y/Z). Valid domain: Z > 0 and (X/Z)^2 + (Y/Z)^2 below the radius where the radial
/// distortion stops being monotonic (beyond it the image folds, so such points are rejected).
class PinholeRadtan final : public CameraModel {
 public:
  /// `parameters` = fx, fy, cx, cy, k1, k2, p1, p2 [, k3] (pixels; distortion dimensionless).
  /// Throws InputError (field "parameters") on a wrong count, non-finite values or a focal <= 0.
  PinholeRadtan(int width, int height, const std::vector<double>& parameters);

  std::string_view modelName() const override { return "pinhole-radtan"; }
  /// fx, fy, cx, cy, k1, k2, p1, p2, and k3 only when it is non-zero.
  std::vector<double> parameters() const override;
  bool project(const Eigen::Vector3d& p_C, Eigen::Vector2d& uv,
               Eigen::Matrix<double, 2, 3>* J = nullptr) const override;
  bool unproject(const Eigen::Vector2d& uv, Eigen::Vector3d& bearing) const override;
  std::unique_ptr<CameraModel> clone() const override;

  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  const detail::RadtanDistortion& distortion() const { return distortion_; }

 private:
  double fx_;
  double fy_;
  double cx_;
  double cy_;
  detail::RadtanDistortion distortion_;
};

}  // namespace dlvins::camera
