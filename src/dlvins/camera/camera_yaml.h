#pragma once
/// \file
/// Camera calibration files: EuRoC/ASL `sensor.yaml` (also TUM-VI and Kalibr-style `omni`) and
/// dlvins's own camera YAML (see docs/conventions.md).

#include <filesystem>
#include <string>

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

}  // namespace dlvins::camera
