#include "dlvins/camera/camera_model.h"

#include <array>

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
