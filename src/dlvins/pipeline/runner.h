#pragma once
/// \file
/// Runs reader -> front-end -> estimator and collects the outputs: on one thread (`sequential`),
/// or with image decoding, the front-end and the estimator on their own threads joined by bounded
/// queues. Both give the same result: the estimator sees the same events in the same order.

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "dlvins/config/option_registry.h"
#include "dlvins/core/timing.h"
#include "dlvins/estimator/estimator.h"
#include "dlvins/frontend/track/lk_tracker.h"
#include "dlvins/io/euroc/euroc_reader.h"
#include "dlvins/io/trajectory.h"

namespace dlvins::pipeline {

struct RunOptions {
  std::string frontend = "gftt_lk";  ///< "<extractor>_lk"
  std::string mode = "stereo";       ///< only stereo in this version
  io::EurocReaderOptions reader;
  frontend::ExtractorOptions extractor;
  frontend::LkTrackerOptions tracker;
  estimator::EstimatorOptions estimator;
  /// IMU noise densities used by the estimator; 0 = the dataset's imu0/sensor.yaml value. Real
  /// IMUs are usually run with inflated values (VINS-Fusion's EuRoC file: 0.01, 1e-4, 0.1, 1e-3).
  ImuNoise imu_noise{0.0, 0.0, 0.0, 0.0};
  bool sequential = false;          ///< everything on the caller's thread, no solver time cap (reproducible)
  std::size_t queue_capacity = 16;  ///< front-end -> estimator events in flight
  /// Threaded runs: image frames decoded ahead of the front-end on a thread of their own; 0 = the
  /// front-end decodes (PNG decoding takes about 4.5 ms per 752x480 image here).
  int decode_ahead = 4;
  /// The estimator takes every n-th tracked frame (the front-end tracks all of them): VINS-Fusion's
  /// default runs its back-end on every second frame.
  int estimate_every = 1;
};

struct FrameLog {
  Timestamp t_ns = 0;
  std::size_t features_cam0 = 0, features_cam1 = 0;
  double frontend_ms = 0.0, estimator_ms = 0.0;
  bool initialized = false;
  bool estimated = true;  ///< given to the estimator (see RunOptions::estimate_every)
  std::string failure;
  estimator::EstimatorMetrics metrics;
};

struct RunResult {
  io::Trajectory odometry;  ///< body pose per processed frame once initialized
  std::vector<FrameLog> frames;
  std::size_t frames_in = 0;
  double wall_s = 0.0;
  double init_time_s = -1.0;  ///< from the first frame to the first estimate [s]
  int failures = 0;           ///< estimator resets
  std::vector<std::string> reset_reasons;  ///< "<stamp>: <why>" per reset
  std::vector<SE3> extrinsics;             ///< final T_B_C per camera (estimated when enabled)
  double time_offset_s = 0.0;              ///< final camera-IMU time offset [s]
  std::map<std::string, TimingStats> timing;  ///< per stage
};

/// Binds every option of a run to a dotted key (tracker.max_features, estimator.window_size, ...).
void registerRunOptions(RunOptions& options, config::OptionRegistry& registry);

/// Composes a run's configuration: configs/datasets/<dataset>.yaml, configs/frontends/<frontend>.yaml
/// and configs/modes/<mode>.yaml from `configs_dir` (each if present), then `extra_files`, then
/// `assignments` ("key=value"). The front-end and mode come from `options` unless overridden there.
void composeRunOptions(RunOptions& options, const std::filesystem::path& configs_dir, const std::string& dataset,
                       const std::vector<std::string>& extra_files, const std::vector<std::string>& assignments);

/// InputError for an unknown front-end or mode.
RunResult runPipeline(const std::filesystem::path& dataset, const RunOptions& options);

/// Writes odometry.tum, feature_tracker.csv, estimator_metrics.csv and summary.json into `out`.
void writeRunOutputs(const RunResult& result, const std::filesystem::path& out);

}  // namespace dlvins::pipeline
