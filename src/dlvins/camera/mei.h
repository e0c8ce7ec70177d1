#pragma once
/// \file
/// MEI unified omnidirectional model with radial-tangential distortion (Mei & Rives 2007; Kalibr's
/// "omni" + "radtan", OpenCV's cv::omnidir).

#include <memory>
#include <string_view>
#include <vector>

#include "dlvins/camera/camera_model.h"
#include "dlvins/camera/radtan_distortion.h"

namespace dlvins::camera {

/// The point is put on the unit sphere, p_s = p / |p|, projected from (0, 0, -xi) onto the plane
/// m = (x_s, y_s) / (z_s + xi), distorted with radial-tangential k1 k2 p1 p2 and mapped with
/// fx fy cx cy. Valid domain: z_s > -min(xi, 1/xi) - for xi <= 1 that is z + xi |p| > 0, for
/// xi > 1 the limit where the sphere-to-plane map folds (|m|^2 = 1 / (xi^2 - 1)) - and |m| inside
/// the monotonic range of the distortion.
class Mei final : public CameraModel {
 public:
  /// `parameters` = xi, fx, fy, cx, cy, k1, k2, p1, p2 (xi >= 0 dimensionless; pixels).
  /// Throws InputError (field "parameters") on a wrong count, non-finite values, a focal <= 0 or
  /// xi < 0.
  Mei(int width, int height, const std::vector<double>& parameters);

  std::string_view modelName() const override { return "mei"; }
  /// xi, fx, fy, cx, cy, k1, k2, p1, p2.
  std::vector<double> parameters() const override;
  bool project(const Eigen::Vector3d& p_C, Eigen::Vector2d& uv,
               Eigen::Matrix<double, 2, 3>* J = nullptr) const override;
  bool unproject(const Eigen::Vector2d& uv, Eigen::Vector3d& bearing) const override;
  std::unique_ptr<CameraModel> clone() const override;

  double xi() const { return xi_; }

 private:
  double xi_;
  double fx_;
  double fy_;
  double cx_;
  double cy_;
  detail::RadtanDistortion distortion_;
  double min_z_s_;  ///< -min(xi, 1/xi): bearings need z_s above this
};

}  // namespace dlvins::camera
