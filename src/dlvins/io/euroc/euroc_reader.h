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
#include "dlvins/io/source.h"
#include "dlvins/io/trajectory.h"

namespace dlvins::io {

/// The reader takes the options every source takes (io/source.h).
using EurocReaderOptions = SourceOptions;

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
  /// cam0 frames without an image of another camera within the sync tolerance (emitted with
  /// the cameras before the missing one).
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
  void readImu(bool calibration_required);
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

/// camN/data.csv of a camera folder: stamps (increasing) and image files (each checked to exist).
/// Errors name the file, line and field.
struct EurocImageList {
  std::vector<Timestamp> stamps;
  std::vector<std::filesystem::path> files;
};
EurocImageList readEurocImageList(const std::filesystem::path& cam_dir);
/// imu0/data.csv: samples with increasing stamps; errors name the file, line and field.
/// `file_order`: the samples as the file has them, stamps not checked to increase (the run's
/// source: its faults.* policies handle them); else InputError at the first that does not.
std::vector<ImuSample> readEurocImuCsv(const std::filesystem::path& csv, bool file_order = false);
/// Writes imu0/data.csv in EuRoC's layout, every value the shortest text that reads back exactly.
void writeEurocImuCsv(const std::vector<ImuSample>& samples, const std::filesystem::path& path);

/// The `euroc` source: an EurocReader with its Rig (T_B_I applied to the cameras).
std::unique_ptr<SensorSource> makeEurocSource(const std::filesystem::path& dataset, const SourceOptions& options);
/// A folder holding mav0/cam0, or mav0's own folder.
bool looksLikeEuroc(const std::filesystem::path& path);

}  // namespace dlvins::io
