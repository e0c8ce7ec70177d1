#pragma once
/// \file
/// Camera models behind one interface: pinhole + radial-tangential (EuRoC), equidistant /
/// Kannala-Brandt KB4 (fisheye), MEI unified omnidirectional. Pixel convention: (0, 0) is the
/// centre of the top-left pixel (OpenCV's convention, the one EuRoC / Kalibr calibrations use).

#include <cmath>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "dlvins/core/image.h"
#include "dlvins/core/se3.h"

namespace dlvins::camera {

/// Projection model of one camera. Points are in the camera frame C (z forward, x right, y down).
class CameraModel {
 public:
  virtual ~CameraModel() = default;

  /// Registry name: "pinhole-radtan", "equidistant" or "mei".
  virtual std::string_view modelName() const = 0;
  int width() const { return width_; }
  int height() const { return height_; }

  /// All parameters in the model's documented order (intrinsics, then distortion).
  virtual std::vector<double> parameters() const = 0;

  /// Projects p_C to pixels. Returns false when the point cannot be imaged (behind the camera or
  /// outside the model's valid domain); `uv` is then unspecified. With `J`, also writes
  /// d(uv)/d(p_C) (analytic).
  virtual bool project(const Eigen::Vector3d& p_C, Eigen::Vector2d& uv,
                       Eigen::Matrix<double, 2, 3>* J = nullptr) const = 0;

  /// Back-projects a pixel to a unit-norm bearing in C (iterative undistortion). Returns false
  /// when the iteration does not converge or the pixel is outside the model's domain.
  virtual bool unproject(const Eigen::Vector2d& uv, Eigen::Vector3d& bearing) const = 0;

  /// Back-projects a pixel onto the normalized plane (z = 1): `xy` = bearing.xy / bearing.z. With
  /// `J`, also writes d(xy)/d(uv) [1/px], the inverse of the projection's Jacobian d(uv)/d(xy)
  /// at that point (exact by the inverse function theorem, for every model). False where
  /// unproject fails, the bearing does not point forward (z <= 1e-6) or the projection is singular.
  bool unprojectToPlane(const Eigen::Vector2d& uv, Eigen::Vector2d& xy, Eigen::Matrix2d* J = nullptr) const;

  /// Whether `uv` lies inside the image, `border` pixels away from its edges.
  bool inImage(const Eigen::Vector2d& uv, double border = 0.0) const;

  virtual std::unique_ptr<CameraModel> clone() const = 0;

 protected:
  CameraModel(int width, int height) : width_(width), height_(height) {}
  CameraModel(const CameraModel&) = default;
  CameraModel& operator=(const CameraModel&) = default;

 private:
  int width_;
  int height_;
};

/// Makes a model by registry name with `parameters` in that model's order:
///  - "pinhole-radtan": fx, fy, cx, cy, k1, k2, p1, p2 [, k3]
///  - "equidistant":    fx, fy, cx, cy, k1, k2, k3, k4
///  - "mei":            xi, fx, fy, cx, cy, k1, k2, p1, p2
/// Throws InputError with field "parameters" on a wrong count, a non-finite value, a non-positive
/// focal length or (MEI) xi < 0; field "width" / "height" on a non-positive image size; field
/// "model" on an unknown name.
std::unique_ptr<CameraModel> makeCameraModel(std::string_view name, int width, int height,
                                             const std::vector<double>& parameters);

/// Registry names, for --help texts and error messages.
std::vector<std::string> cameraModelNames();

/// A camera with its model and its pose in the body (IMU) frame.
struct CameraCalibration {
  std::string name;                     ///< e.g. "cam0"
  std::shared_ptr<const CameraModel> model;
  SE3 T_B_C;                            ///< maps points in the camera frame into the body frame
  double rate_hz = 0.0;                 ///< 0 when unknown
  /// Validity mask (image size; non-zero = usable pixel) that every extractor and tracker
  /// respects; null = the whole image (reader.mask.camN).
  std::shared_ptr<const Image8U> mask{};
  /// Whether pixel `px` (continuous coordinates, (0,0) = centre of the top-left pixel) is usable.
  bool usable(double x, double y) const {
    if (!mask) return true;
    const long xi = std::lround(x), yi = std::lround(y);
    return xi >= 0 && yi >= 0 && xi < mask->width && yi < mask->height &&
           mask->pixels[static_cast<std::size_t>(yi) * static_cast<std::size_t>(mask->width) + static_cast<std::size_t>(xi)] != 0;
  }
};

}  // namespace dlvins::camera
