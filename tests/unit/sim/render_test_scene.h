#pragma once
/// \file
/// Shared helpers for the world and renderer tests: a trajectory, camera poses, the EuRoC cameras
/// and interpolation. Test-only code.

#include <cmath>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "dlvins/camera/camera_model.h"
#include "dlvins/core/image.h"
#include "dlvins/core/se3.h"

namespace dlvins::sim::testing {

/// A 4 x 3 m figure of eight at 1.0-1.6 m height with a small wobble: a MAV-like flight.
inline std::vector<Eigen::Vector3d> figureEight(int n) {
  std::vector<Eigen::Vector3d> positions;
  positions.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double s = 2.0 * M_PI * i / n;
    positions.emplace_back(2.0 * std::sin(s) + 0.05 * std::sin(17.0 * s), 1.5 * std::sin(2.0 * s),
                           1.3 + 0.3 * std::sin(3.0 * s));
  }
  return positions;
}

/// Camera (z forward, x right, y down) at `position` looking along `forward`, world z up.
inline SE3 lookAlong(const Eigen::Vector3d& position, const Eigen::Vector3d& forward) {
  const Eigen::Vector3d z = forward.normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R << x, y, z;
  return SE3(R, position);
}

/// Looking along the direction of travel at sample i, slightly down.
inline SE3 poseAlong(const std::vector<Eigen::Vector3d>& positions, std::size_t i) {
  const Eigen::Vector3d forward = (positions[(i + 1) % positions.size()] - positions[i]).normalized();
  return lookAlong(positions[i], forward - 0.2 * Eigen::Vector3d::UnitZ());
}

inline std::shared_ptr<const camera::CameraModel> eurocCam0() {
  return camera::makeCameraModel(
      "pinhole-radtan", 752, 480,
      {458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05});
}

inline std::shared_ptr<const camera::CameraModel> eurocCam1() {
  return camera::makeCameraModel(
      "pinhole-radtan", 752, 480,
      {457.587, 456.134, 379.999, 255.238, -0.28368365, 0.07451284, -0.00010473, -3.55590700e-05});
}

/// T_B_C of EuRoC's cam0 / cam1 (mav0/cam*/sensor.yaml, T_BS).
inline SE3 eurocT_B_C0() {
  Eigen::Matrix4d T;
  T << 0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975, 0.999557249008, 0.0149672133247,
      0.025715529948, -0.064676986768, -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949, 0.0, 0.0,
      0.0, 1.0;
  return SE3::fromMatrix(T);
}

inline SE3 eurocT_B_C1() {
  Eigen::Matrix4d T;
  T << 0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556, 0.999598781151, 0.0130119051815,
      0.0251588363115, 0.0453689425024, -0.0253898008918, 0.0179005838253, 0.999517347078, 0.00786212447038, 0.0, 0.0,
      0.0, 1.0;
  return SE3::fromMatrix(T);
}

/// Bilinear interpolation of a row-major float image at (x, y) (pixel centres at integers).
inline double bilinear(const std::vector<float>& image, int width, int height, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= width || y0 + 1 >= height) return std::nan("");
  const double fx = x - x0, fy = y - y0;
  auto at = [&](int xx, int yy) { return static_cast<double>(image[static_cast<std::size_t>(yy) * width + xx]); };
  return (1 - fy) * ((1 - fx) * at(x0, y0) + fx * at(x0 + 1, y0)) +
         fy * ((1 - fx) * at(x0, y0 + 1) + fx * at(x0 + 1, y0 + 1));
}

inline std::vector<float> toFloat(const Image8U& image) { return {image.pixels.begin(), image.pixels.end()}; }

}  // namespace dlvins::sim::testing
