#pragma once
/// \file
/// Camera calibration files: EuRoC/ASL `sensor.yaml` (also TUM-VI and Kalibr-style `omni`) and
/// dlvins's own camera YAML (see docs/conventions.md).

#include <cstddef>
#include <filesystem>
#include <string>

#include <Eigen/Core>

#include "dlvins/camera/camera_model.h"

namespace dlvins::camera {

/// Reads a calibration file, detecting its flavour by its keys: `camera_model` +
/// `distortion_model` (EuRoC/ASL sensor.yaml) or `model` (dlvins). Errors name the file, the
/// line and the key.
CameraCalibration loadCameraYaml(const std::filesystem::path& path);

/// Writes dlvins's own camera YAML (round-trips through loadCameraYaml).
void saveCameraYaml(const CameraCalibration& calibration, const std::filesystem::path& path);

/// Writes an EuRoC/ASL sensor.yaml (what the simulator writes; readable by peers' EuRoC readers).
void saveEurocSensorYaml(const CameraCalibration& calibration, const std::filesystem::path& path,
                         const std::string& comment = "");

/// The 16 values of `T` row-major as a YAML flow list in EuRoC's `T_BS: data:` layout: four per
/// line, later lines indented by `indent` columns (one less when their first value is negative, so
/// the digits line up), every value the shortest text that reads back exactly, always with a '.'.
std::string formatMatrixRows(const Eigen::Matrix4d& T, std::size_t indent);

}  // namespace dlvins::camera
