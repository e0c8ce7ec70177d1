#include "dlvins/io/calibration_folder.h"

#include <fmt/format.h>

#include "dlvins/camera/camera_yaml.h"
#include "dlvins/config/yaml_file.h"
#include "dlvins/core/atomic_write.h"
#include "dlvins/core/error.h"
#include "dlvins/io/image_io.h"

namespace dlvins::io {
namespace fs = std::filesystem;

ImuCalibration readImuSensorYaml(const fs::path& yaml) {
  if (!fs::exists(yaml)) throw InputError("IMU calibration file not found", {yaml.string(), 0, ""});
  ImuCalibration imu;
  const config::YamlFile file(yaml);
  const auto& root = file.root();
  if (file.has(root, "T_BS")) imu.T_B_I = SE3::fromMatrix(file.rigidTransform(root, "T_BS"));
  imu.rate_hz = file.number(root, "rate_hz", imu.rate_hz);
  auto& n = imu.noise;
  n.gyro_noise_density = file.number(root, "gyroscope_noise_density", n.gyro_noise_density);
  n.gyro_random_walk = file.number(root, "gyroscope_random_walk", n.gyro_random_walk);
  n.accel_noise_density = file.number(root, "accelerometer_noise_density", n.accel_noise_density);
  n.accel_random_walk = file.number(root, "accelerometer_random_walk", n.accel_random_walk);
  return imu;
}

void writeImuSensorYaml(const ImuCalibration& imu, const fs::path& yaml, const std::string& comment) {
  writeFileAtomically(
      yaml, fmt::format("#Default imu sensor yaml file\n"
                        "sensor_type: imu\n"
                        "comment: {}\n\n"
                        "# Sensor extrinsics wrt. the body-frame.\n"
                        "T_BS:\n  cols: 4\n  rows: 4\n"
                        "  data: {}\n"
                        "rate_hz: {}\n\n"
                        "# inertial sensor noise model parameters (static)\n"
                        "gyroscope_noise_density: {}     # [ rad / s / sqrt(Hz) ]   ( gyro \"white noise\" )\n"
                        "gyroscope_random_walk: {}       # [ rad / s^2 / sqrt(Hz) ] ( gyro bias diffusion )\n"
                        "accelerometer_noise_density: {}  # [ m / s^2 / sqrt(Hz) ]   ( accel \"white noise\" )\n"
                        "accelerometer_random_walk: {}    # [ m / s^3 / sqrt(Hz) ].  ( accel bias diffusion )\n",
                        comment.empty() ? std::string("dlvins") : comment,
                        camera::formatMatrixRows(imu.T_B_I.matrix(), 9), imu.rate_hz, imu.noise.gyro_noise_density,
                        imu.noise.gyro_random_walk, imu.noise.accel_noise_density, imu.noise.accel_random_walk));
}

CalibrationFolder readCalibrationFolder(const fs::path& dir, int max_cameras) {
  if (!fs::is_directory(dir)) throw InputError("calibration folder not found", {dir.string(), 0, "reader.calibration"});
  const fs::path root = fs::is_directory(dir / "mav0") ? dir / "mav0" : dir;
  CalibrationFolder out;
  for (int c = 0; max_cameras == 0 || c < max_cameras; ++c) {
    const fs::path yaml = root / fmt::format("cam{}", c) / "sensor.yaml";
    if (!fs::exists(yaml)) {
      if (c == 0 || c < max_cameras)
        throw InputError(fmt::format("camera calibration cam{}/sensor.yaml not found", c),
                         {yaml.string(), 0, "reader.calibration"});
      break;
    }
    camera::CameraCalibration calib = camera::loadCameraYaml(yaml);
    calib.name = fmt::format("cam{}", c);
    out.cameras.push_back(std::move(calib));
  }
  out.imu = readImuSensorYaml(root / "imu0" / "sensor.yaml");
  return out;
}

void loadMasks(std::vector<camera::CameraCalibration>& cameras, const SourceOptions& options) {
  const std::string* files[] = {&options.mask.cam0, &options.mask.cam1};
  for (std::size_t c = 0; c < cameras.size() && c < std::size(files); ++c) {
    if (files[c]->empty()) continue;
    const std::string field = fmt::format("mask.cam{}", c);
    const fs::path path = options.resolve(*files[c], field);
    Image8U mask;
    try {
      mask = readGrayImage(path);
    } catch (const InputError& e) {
      throw InputError(e.detail(), {path.string(), 0, "reader." + field});
    }
    const auto& m = *cameras[c].model;
    if (mask.width != m.width() || mask.height != m.height())
      throw InputError(fmt::format("mask is {}x{}, camera {} is {}x{}", mask.width, mask.height, c, m.width(), m.height()),
                       {path.string(), 0, "reader." + field});
    std::size_t usable = 0;
    for (auto& p : mask.pixels) usable += p != 0;
    if (usable == 0) throw InputError("mask has no usable pixel", {path.string(), 0, "reader." + field});
    cameras[c].mask = std::make_shared<const Image8U>(std::move(mask));
  }
}

}  // namespace dlvins::io
