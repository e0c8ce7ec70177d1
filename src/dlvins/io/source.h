#pragma once
/// \file
/// The data contract every input provides: a `Rig` (the cameras' and the IMU's calibration) and a
/// time-ordered stream of measurements (IMU samples and synchronized image frames). Sources are
/// chosen by name (`--source euroc`) or detected from the path (`--source auto`); a new input is
/// one SensorSource implementation plus one registration (io/source_registry.cpp, or
/// `sourceRegistry().add` from anywhere).

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "dlvins/camera/camera_model.h"
#include "dlvins/core/imu_params.h"
#include "dlvins/core/packets.h"
#include "dlvins/core/registry.h"
#include "dlvins/io/trajectory.h"

namespace dlvins::config {
class OptionScope;
}

namespace dlvins::io {

using Measurement = std::variant<ImuSample, ImageFrame>;

/// The sensors of a data set. The estimator works in the IMU frame: `cameras[c].T_B_C` here is the
/// camera's pose in the IMU frame (the data's T_B_C composed with T_B_I^-1), and `T_B_I` is kept
/// to express estimates in the data's body frame (the frame its ground truth is given in).
struct Rig {
  std::vector<camera::CameraCalibration> cameras;  ///< T_B_C = T_I_C: camera into IMU frame
  ImuCalibration imu;                              ///< noise, rate, and T_B_I (IMU into body frame)
  /// The data's body frame is the IMU frame (T_B_I is the identity, as in EuRoC).
  bool imuIsBody() const;
  /// A rig from the data's calibration: cameras with T_B_C in the body frame, the IMU at T_B_I.
  static Rig fromBodyFrame(std::vector<camera::CameraCalibration> cameras_in_body, ImuCalibration imu);
  /// A pose of the IMU frame (T_W_I) as the pose of the data's body frame (T_W_B).
  SE3 bodyPose(const SE3& T_W_I) const;
};

/// Options every source understands (keys `reader.*`).
struct SourceOptions {
  double start_s = 0.0;  ///< skip this many seconds after the first image [s]
  double end_s = 0.0;    ///< stop this many seconds after the first image; 0 = to the end [s]
  int stride = 1;        ///< emit every stride-th image frame (1 = every frame)
  int max_cameras = 0;   ///< use cam0..cam{n-1}; 0 = every camera found (the run sets 1 in mono)
  /// Images of cam1.. are paired to cam0 when their stamps differ by at most this [ns].
  Timestamp sync_tolerance_ns = 1'000'000;

  /// Calibration for data that carries none (bags), or to replace a folder's own: a folder laid
  /// out like EuRoC's mav0 with only the yaml files (cam0/sensor.yaml, cam1/sensor.yaml, ...,
  /// imu0/sensor.yaml). A relative path is looked up in the working directory, then beside the
  /// dataset config (configs/datasets/). Empty = the data's own.
  std::string calibration{};
  /// Validity masks (non-zero = usable pixel), one image file per camera, same lookup as
  /// `calibration`; empty = the whole image. Every extractor and tracker respects them.
  struct Masks {
    std::string cam0{}, cam1{};
  } mask{};
  /// Bag topics (rosbag1, rosbag2 sources).
  struct Topics {
    std::string cam0 = "/cam0/image_raw";
    std::string cam1 = "/cam1/image_raw";
    std::string imu = "/imu0";
  } topics{};
  /// Bags: which time a message has: "header" (its header stamp) or "receive" (bag time).
  std::string stamp = "header";
  /// Added to every image stamp, so that image time + offset = IMU time (VINS-Fusion's `td`, e.g. a
  /// known camera delay) [ns].
  Timestamp time_offset_ns = 0;
  /// Folder of the dataset config the options came from (set by the run; for relative paths).
  std::string config_dir{};

  /// The file a relative `calibration` / `mask` path names: as given when it exists, else under
  /// `config_dir`; InputError naming `field` when neither exists.
  std::filesystem::path resolve(const std::string& path, const std::string& field) const;

  /// InputError (field named) when an option is out of range.
  void validate() const;
};
void describeOptions(config::OptionScope& scope, SourceOptions& options);
void describeOptions(config::OptionScope& scope, SourceOptions::Masks& options);
void describeOptions(config::OptionScope& scope, SourceOptions::Topics& options);

class SensorSource {
 public:
  virtual ~SensorSource() = default;
  virtual std::string name() const = 0;
  virtual const Rig& rig() const = 0;
  /// Next measurement in time order (an IMU sample stamped like an image comes first); nullopt at
  /// the end. Frames carry one image per rig camera.
  virtual std::optional<Measurement> next() = 0;
  /// Image frames the source will emit, if known up front (0 = unknown).
  virtual std::size_t frameCount() const { return 0; }
  /// What the source counted (skipped or unpaired messages, gaps, ...), for summary.json.
  virtual std::map<std::string, double> counters() const { return {}; }
  /// The ground truth of the data's body frame, when the data has one.
  virtual std::optional<Trajectory> groundTruth() const { return std::nullopt; }
};

struct SourceKind {
  std::function<std::unique_ptr<SensorSource>(const std::filesystem::path&, const SourceOptions&)> make;
  /// Whether a path looks like this kind of data (for `--source auto`).
  std::function<bool(const std::filesystem::path&)> detects;
};

/// Sources by name; built-ins: euroc.
Registry<SourceKind>& sourceRegistry();

/// Opens `path` with the source named `name`, or with the first registered source that detects it
/// when `name` is "auto" (InputError naming `source` when none does).
std::unique_ptr<SensorSource> openSource(const std::string& name, const std::filesystem::path& path,
                                         const SourceOptions& options);

}  // namespace dlvins::io
