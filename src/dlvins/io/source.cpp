#include "dlvins/io/source.h"

#include <cmath>

#include <fmt/format.h>

#include "dlvins/config/option_registry.h"
#include "dlvins/core/error.h"
#include "dlvins/io/euroc/euroc_reader.h"

namespace dlvins::io {

bool Rig::imuIsBody() const {
  return imu.T_B_I.translation() == Eigen::Vector3d::Zero() &&
         imu.T_B_I.quaternion().coeffs() == Eigen::Quaterniond::Identity().coeffs();
}

Rig Rig::fromBodyFrame(std::vector<camera::CameraCalibration> cameras_in_body, ImuCalibration imu) {
  Rig rig;
  rig.imu = std::move(imu);
  rig.cameras = std::move(cameras_in_body);
  if (!rig.imuIsBody()) {
    const SE3 T_I_B = rig.imu.T_B_I.inverse();
    for (auto& c : rig.cameras) c.T_B_C = T_I_B * c.T_B_C;
  }
  return rig;
}

SE3 Rig::bodyPose(const SE3& T_W_I) const { return imuIsBody() ? T_W_I : T_W_I * imu.T_B_I.inverse(); }

void describeOptions(config::OptionScope& s, SourceOptions::Masks& o) {
  s.add("cam0", o.cam0, "validity mask image of cam0 (non-zero = usable pixel), empty = the whole image");
  s.add("cam1", o.cam1, "validity mask image of cam1 (non-zero = usable pixel), empty = the whole image");
}

void describeOptions(config::OptionScope& s, SourceOptions::Topics& o) {
  s.add("cam0", o.cam0, "bag topic of cam0 (sensor_msgs/Image or sensor_msgs/CompressedImage)");
  s.add("cam1", o.cam1, "bag topic of cam1");
  s.add("imu", o.imu, "bag topic of the IMU (sensor_msgs/Imu)");
}

void describeOptions(config::OptionScope& s, SourceOptions& o) {
  s.add("start_s", o.start_s, "skip this much of the sequence after its first image [s]").atLeast(0.0);
  s.add("end_s", o.end_s, "stop this far into the sequence [s], 0 = to the end").atLeast(0.0);
  s.add("stride", o.stride, "use every n-th image frame").atLeast(1);
  s.internal("max_cameras", "set by the mode: 1 in mono, every camera in stereo");
  s.add("sync_tolerance_ns", o.sync_tolerance_ns, "images of cam1.. pair with cam0 within this [ns]").atLeast(0);
  s.add("calibration", o.calibration,
        "folder with cam0/sensor.yaml, cam1/sensor.yaml, imu0/sensor.yaml (EuRoC layout) for data without "
        "its own calibration (bags), or to replace it; empty = the data's own");
  s.nested("mask", o.mask);
  s.nested("topics", o.topics);
  s.add("stamp", o.stamp, "bags: stamp messages by their header ('header') or by bag time ('receive')")
      .oneOf({"header", "receive"});
  s.add("time_offset_ns", o.time_offset_ns, "added to every image stamp (image time + offset = IMU time, VINS-Fusion's td) [ns]");
  s.internal("config_dir", "folder of the dataset config, for relative calibration and mask paths");
  s.check("end_s", [&o] {
    return o.end_s > 0.0 && o.end_s <= o.start_s ? std::string("must be greater than start_s (or 0)") : std::string();
  });
}

std::filesystem::path SourceOptions::resolve(const std::string& path, const std::string& field) const {
  const std::filesystem::path p(path);
  if (std::filesystem::exists(p)) return p;
  if (p.is_relative() && !config_dir.empty() && std::filesystem::exists(std::filesystem::path(config_dir) / p))
    return std::filesystem::path(config_dir) / p;
  throw InputError(config_dir.empty() ? std::string("not found")
                                      : fmt::format("not found (also not under {})", config_dir),
                   {path, 0, "reader." + field});
}

void SourceOptions::validate() const {
  config::validateOptions("reader", *this);
  if (max_cameras < 0) throw InputError("must be >= 0", {"", 0, "reader.max_cameras"});
}

Registry<SourceKind>& sourceRegistry() {
  static Registry<SourceKind> registry("source", "source", [](Registry<SourceKind>& r) {
    // Built-in sources: one line each.
    r.add(
        "euroc",
        {[](const std::filesystem::path& p, const SourceOptions& o) { return makeEurocSource(p, o); }, &looksLikeEuroc},
        "EuRoC/ASL folder (mav0/cam0, cam1, imu0; also TUM-VI and `dlvins simulate` output)");
  });
  return registry;
}

std::unique_ptr<SensorSource> openSource(const std::string& name, const std::filesystem::path& path,
                                         const SourceOptions& options) {
  Registry<SourceKind>& registry = sourceRegistry();
  if (name != "auto") return registry.get(name).make(path, options);
  if (!std::filesystem::exists(path)) throw InputError("dataset not found", {path.string(), 0, "--dataset"});
  for (const auto& kind : registry.names())
    if (const SourceKind k = registry.get(kind); k.detects && k.detects(path)) return k.make(path, options);
  throw InputError(fmt::format("no source recognizes this path (known sources: {}; choose one with --source)",
                               fmt::join(registry.names(), ", ")),
                   {path.string(), 0, "source"});
}

}  // namespace dlvins::io
