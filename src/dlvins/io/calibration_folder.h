#pragma once
/// \file
/// Calibration laid out as an EuRoC/ASL mav0 folder without data: camN/sensor.yaml (any camera
/// YAML that camera::loadCameraYaml reads) and imu0/sensor.yaml (EuRoC's IMU keys). The folder
/// readers use their own; bags, which carry no calibration, name one (`reader.calibration`,
/// configs/datasets/<name>/), and `dlvins convert` writes one beside the data it converts.

#include <filesystem>
#include <string>
#include <vector>

#include "dlvins/camera/camera_model.h"
#include "dlvins/core/imu_params.h"
#include "dlvins/io/source.h"

namespace dlvins::io {

/// An imu0/sensor.yaml: T_BS (T_B_I), rate_hz, noise densities and random walks; keys that are
/// absent keep ImuCalibration's defaults. Errors name the file, line and key.
ImuCalibration readImuSensorYaml(const std::filesystem::path& yaml);
/// Writes an imu0/sensor.yaml that readImuSensorYaml reads back to the same values.
void writeImuSensorYaml(const ImuCalibration& imu, const std::filesystem::path& yaml, const std::string& comment = "");

struct CalibrationFolder {
  std::vector<camera::CameraCalibration> cameras;  ///< T_B_C in the data's body frame, names cam0, cam1, ...
  ImuCalibration imu;
};
/// cam0..cam{n-1}/sensor.yaml (n = max_cameras, or every camN folder found when 0) and
/// imu0/sensor.yaml, all required. InputError naming the missing file.
CalibrationFolder readCalibrationFolder(const std::filesystem::path& dir, int max_cameras);

/// Loads the masks `options.mask.camN` into the cameras (InputError naming reader.mask.camN when
/// the file is missing, not an image, or not the camera's size). A mask for a camera the run does
/// not use is ignored.
void loadMasks(std::vector<camera::CameraCalibration>& cameras, const SourceOptions& options);

}  // namespace dlvins::io
