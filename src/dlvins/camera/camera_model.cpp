#include "dlvins/camera/camera_model.h"

#include <array>
#include <cmath>

#include <Eigen/LU>
#include <fmt/format.h>

#include "dlvins/camera/equidistant.h"
#include "dlvins/camera/mei.h"
#include "dlvins/camera/pinhole_radtan.h"
#include "dlvins/core/error.h"

namespace dlvins::camera {
namespace {

using Factory = std::unique_ptr<CameraModel> (*)(int, int, const std::vector<double>&);

struct RegistryEntry {
  std::string_view name;
  Factory make;
};

template <typename Model>
std::unique_ptr<CameraModel> makeModel(int width, int height, const std::vector<double>& parameters) {
  return std::make_unique<Model>(width, height, parameters);
}

/// The registry: one line per model.
constexpr std::array<RegistryEntry, 3> kRegistry{{
    {"pinhole-radtan", &makeModel<PinholeRadtan>},
    {"equidistant", &makeModel<Equidistant>},
    {"mei", &makeModel<Mei>},
}};

}  // namespace

bool CameraModel::inImage(const Eigen::Vector2d& uv, double border) const {
  // Pixel centres run from 0 to width - 1 (OpenCV convention).
  return uv.x() >= border && uv.y() >= border && uv.x() <= width_ - 1 - border && uv.y() <= height_ - 1 - border;
}

bool CameraModel::unprojectToPlane(const Eigen::Vector2d& uv, Eigen::Vector2d& xy, Eigen::Matrix2d* J) const {
  Eigen::Vector3d bearing;
  if (!unproject(uv, bearing) || !(bearing.z() > 1e-6)) return false;
  xy = bearing.head<2>() / bearing.z();
  if (!J) return true;
  // On the plane z = 1, d(uv)/d(xy) is the first two columns of d(uv)/d(p_C).
  Eigen::Vector2d uv_again;
  Eigen::Matrix<double, 2, 3> J_uv_p;
  if (!project(Eigen::Vector3d(xy.x(), xy.y(), 1.0), uv_again, &J_uv_p)) return false;
  const Eigen::Matrix2d J_uv_xy = J_uv_p.leftCols<2>();
  const double det = J_uv_xy.determinant();
  if (!std::isfinite(det) || std::abs(det) < 1e-12) return false;
  *J = J_uv_xy.inverse();
  return true;
}

std::unique_ptr<CameraModel> makeCameraModel(std::string_view name, int width, int height,
                                             const std::vector<double>& parameters) {
  for (const auto& entry : kRegistry)
    if (entry.name == name) return entry.make(width, height, parameters);
  throw InputError(fmt::format("unknown camera model '{}' (known: {})", name, fmt::join(cameraModelNames(), ", ")),
                   {"", 0, "model"});
}

std::vector<std::string> cameraModelNames() {
  std::vector<std::string> names;
  for (const auto& entry : kRegistry) names.emplace_back(entry.name);
  return names;
}

}  // namespace dlvins::camera
