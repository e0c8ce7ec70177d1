#pragma once
/// \file
/// EuRoC/ASL dataset folders (also TUM-VI, same layout): mav0/cam*/, imu0/, ground truth.
/// Measurements are streamed in time order; images are decoded only when a consumer asks.

#include <filesystem>
#include <optional>
#include <variant>
#include <vector>

#include "dlvins/camera/camera_model.h"
#include "dlvins/core/imu_params.h"
#include "dlvins/core/packets.h"
#include "dlvins/io/trajectory.h"

namespace dlvins::io {

struct EurocReaderOptions {
  double start_s = 0.0;  ///< skip this many seconds after the first image [s]
  double end_s = 0.0;    ///< stop this many seconds after the first image; 0 = to the end [s]
  int stride = 1;        ///< emit every stride-th image frame (1 = every frame)
  int max_cameras = 0;   ///< use cam0..cam{n-1}; 0 = every camera found (1 = mono)
  /// Images of cam1.. are paired to cam0 when their stamps differ by at most this [ns].
  Timestamp sync_tolerance_ns = 1'000'000;

  /// InputError (field named) when an option is out of range.
  void validate() const;
};

using Measurement = std::variant<ImuSample, ImageFrame>;

class EurocReader {
 public:
  /// `dataset` is the folder holding mav0/ or mav0/ itself. Reads all csv and yaml files up front
  /// (errors name file, line and field); images are only checked to exist.
  explicit EurocReader(const std::filesystem::path& dataset, EurocReaderOptions options = {});

  const std::filesystem::path& mav0() const { return mav0_; }
  const std::vector<camera::CameraCalibration>& cameras() const { return cameras_; }
  const ImuCalibration& imu() const { return imu_calibration_; }
  const std::vector<ImuSample>& imuSamples() const { return imu_; }

  /// Number of image frames that will be emitted (after window, stride and sync).
  std::size_t frameCount() const { return frames_.size(); }
  /// cam0 frames dropped because another camera had no image within the sync tolerance.
  std::size_t unsyncedFrames() const { return unsynced_; }
  Timestamp firstFrameStamp() const;
  Timestamp lastFrameStamp() const;

  /// The ground truth (state_groundtruth_estimate0/, else mocap0/), if the dataset has one.
  std::optional<Trajectory> groundTruth() const;

  /// Next measurement in time order (an IMU sample stamped like an image comes first); nullopt at
  /// the end. IMU samples cover [first frame, last frame] plus one sample on each side.
  std::optional<Measurement> next();
  void rewind();

 private:
  struct FrameFiles {
    Timestamp t_ns;
    std::vector<std::filesystem::path> paths;
  };
  void readCameras(const EurocReaderOptions& options);
  void readImu();
  void selectWindow(const EurocReaderOptions& options);

  std::filesystem::path mav0_;
  std::vector<camera::CameraCalibration> cameras_;
  ImuCalibration imu_calibration_;
  std::vector<ImuSample> imu_;
  std::vector<FrameFiles> frames_;
  std::size_t unsynced_ = 0;
  std::size_t imu_begin_ = 0, imu_end_ = 0;  // emitted IMU index range
  std::size_t next_imu_ = 0, next_frame_ = 0;
};

}  // namespace dlvins::io
