#pragma once
/// \file
/// Runs source -> front-end -> estimator and collects the outputs. The parts are chosen by name
/// (source, extractor, tracker, verifier: see `dlvins run --list-parts`) and run as stages
/// (pipeline/stages.h): on one thread (`sequential`), or with image decoding, the front-end and
/// the estimator on threads of their own joined by bounded queues. Both give the same result: the
/// estimator sees the same events in the same order.

#include <atomic>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "dlvins/config/option_registry.h"
#include "dlvins/core/timing.h"
#include "dlvins/estimator/estimator.h"
#include "dlvins/frontend/tracker.h"
#include "dlvins/io/source.h"
#include "dlvins/io/trajectory.h"
#include "dlvins/loop/loop_closer.h"
#include "dlvins/pipeline/data_faults.h"

namespace dlvins::pipeline {

struct RunOptions {
  std::string source = "auto";       ///< source name (euroc, ...), or auto: detected from the path
  std::string frontend = "gftt_lk";  ///< "<extractor>_<tracker>" (--frontend; --extractor / --tracker name one part)
  std::string mode = "stereo";       ///< stereo (cam0 + cam1) or mono (cam0)
  io::SourceOptions reader;
  frontend::ExtractorOptions extractor;  ///< extractor.*
  frontend::TrackerOptions tracker;      ///< tracker.*: every tracker's
  frontend::LkOptions lk;                ///< tracker.*: the lk tracker's
  frontend::VerifierOptions verifier;    ///< verifier.*
  frontend::MatcherOptions matcher;      ///< matcher.*: the lg / nn trackers' matcher
  frontend::StereoGateOptions stereo;    ///< stereo.*: the lg / nn trackers' cam0-cam1 gate
  estimator::EstimatorOptions estimator;
  loop::LoopOptions loop;  ///< loop.*: the loop closer (none = odometry only)
  /// IMU noise densities used by the estimator; 0 = the dataset's imu0/sensor.yaml value. Real
  /// IMUs are usually run with inflated values (VINS-Fusion's EuRoC file: 0.01, 1e-4, 0.1, 1e-3).
  ImuNoise imu_noise{0.0, 0.0, 0.0, 0.0};
  bool sequential = false;  ///< everything on the caller's thread, no solver time cap (reproducible)
  int queue_capacity = 16;  ///< front-end -> estimator events in flight
  /// Threaded runs: image frames decoded ahead of the front-end on a thread of their own; 0 = the
  /// front-end decodes (PNG decoding takes about 4.5 ms per 752x480 image here).
  int decode_ahead = 4;
  /// The estimator takes every n-th tracked frame (the front-end tracks all of them): VINS-Fusion's
  /// default runs its back-end on every second frame.
  int estimate_every = 1;
  /// Undecodable frames (a broken image file) skipped in a row, each counted and logged, before
  /// the run stops with that frame's error; 0 = stop at the first.
  int max_bad_frames = 3;
  FaultOptions faults;  ///< faults.*: what is done about faults in the data (data_faults.h)
};
void describeOptions(config::OptionScope& scope, RunOptions& options);

struct FrameLog {
  Timestamp t_ns = 0;
  std::size_t features_cam0 = 0, features_cam1 = 0;
  frontend::FrontendStats stats;
  double frontend_ms = 0.0, estimator_ms = 0.0;
  bool initialized = false;
  bool estimated = true;  ///< given to the estimator (see RunOptions::estimate_every)
  std::string failure;
  std::string fault;  ///< the data fault at this frame (name(FaultKind)), "" = none
  estimator::EstimatorMetrics metrics;
};

struct RunResult {
  io::Trajectory odometry;  ///< body pose per processed frame once initialized
  /// With a loop closer: the same poses with its drift correction of that moment (T_W_B).
  io::Trajectory loop_closed;
  /// With a loop closer: the odometry corrected by the final pose graph (loop_final.tum).
  io::Trajectory loop_final;
  std::size_t loop_keyframes = 0;  ///< keyframe events handed to the loop closer
  std::string loop_closer;         ///< its name ("" = none)
  loop::LoopReport loop;           ///< what the loop closer did (loops.csv, summary.json)
  std::vector<FrameLog> frames;  ///< one per frame (empty when RunHooks::on_frame took them)
  std::size_t frames_in = 0;
  double wall_s = 0.0;
  double init_time_s = -1.0;                  ///< from the first frame to the first estimate [s]
  int failures = 0;                           ///< estimator resets
  std::vector<std::string> reset_reasons;     ///< "<stamp>: <why>" per reset
  std::vector<SE3> extrinsics;                ///< final T_B_C per camera (estimated when enabled)
  double time_offset_s = 0.0;                 ///< final camera-IMU time offset [s]
  std::map<std::string, TimingStats> timing;  ///< per stage
  /// CPU time per stage thread [s]: decode, frontend, estimator (the caller's thread), loop;
  /// sequential runs: all_stages (one thread).
  std::map<std::string, double> cpu_s;
  std::string source_name;                    ///< the source that read the data
  bool interrupted = false;                   ///< stopped through RunHooks::stop before the data ended
  std::vector<std::string> bad_frames;        ///< "<stamp>: <error>" per skipped undecodable frame
  std::map<std::string, double> source_counters;  ///< what it counted (SensorSource::counters)
  /// Faults in the data, in time order (at most kListedFaults of each kind; counts are complete).
  std::vector<DataFault> faults;
  std::map<std::string, int> fault_counts;  ///< per kind (name(FaultKind)), every one counted
  std::string stopped_by_fault;             ///< the fault whose policy stopped the run ("" = none)
  static constexpr int kListedFaults = 100;
};

/// Binds every option of a run to a dotted key (tracker.max_features, estimator.window_size, ...),
/// from the option descriptions of its structs.
void registerRunOptions(RunOptions& options, config::OptionRegistry& registry);

/// Composes a run's configuration: configs/datasets/<dataset>.yaml, then extractors/<extractor>.yaml,
/// trackers/<tracker>.yaml, frontends/<extractor>_<tracker>.yaml (the pair's own overrides) and
/// modes/<mode>.yaml from `configs_dir` (each if present), then `extra_files`, then
/// `assignments` ("key=value"). The front-end and mode come from `options` unless overridden there.
/// Validates the result (InputError naming the key).
void composeRunOptions(RunOptions& options, const std::filesystem::path& configs_dir, const std::string& dataset,
                       const std::vector<std::string>& extra_files, const std::vector<std::string>& assignments);

/// Where a run stands, for a progress line (RunHooks::on_progress).
struct RunProgress {
  std::size_t frames = 0;  ///< frames handled so far (tracked, skipped, estimated)
  std::size_t total = 0;   ///< frames the source will emit (0 = unknown)
  std::size_t poses = 0;   ///< poses estimated so far
  int resets = 0;          ///< estimator resets
  int faults = 0;          ///< faults in the data
  bool initialized = false;
};

/// Where a run came from, written into summary.json ("provenance").
struct RunProvenance {
  std::string version;       ///< the software's version (git describe of its source tree where known)
  std::string dataset;       ///< the dataset path as given
  std::string command_line;  ///< the command that ran it
  std::vector<std::pair<std::string, std::string>> options;  ///< every option as composed (key, value)
};

/// Every option of `options` as (key, value) strings, in registration order (provenance, sweeps).
std::vector<std::pair<std::string, std::string>> composedOptionValues(RunOptions options);

/// Ways to watch and stop a run from outside (`dlvins run`: Ctrl-C, the streamed odometry).
struct RunHooks {
  /// Once set (e.g. by a signal handler) the source is read no further: the frames already read
  /// are processed and the run returns what it estimated, with RunResult::interrupted set.
  const std::atomic<bool>* stop = nullptr;
  /// Called on the estimator's thread with every pose as it is estimated (body frame, T_W_B).
  std::function<void(Timestamp, const SE3&)> on_pose;
  /// Called on the estimator's thread after every frame.
  std::function<void(const RunProgress&)> on_progress;
  /// Called with every frame's log row, in time order (on the estimator's thread). When set, the
  /// rows are not kept in RunResult::frames: a long run's memory does not grow with them.
  std::function<void(const FrameLog&)> on_frame;
};

/// Opens the dataset with the source `options.source` and runs it. InputError for an unknown part
/// or mode.
RunResult runPipeline(const std::filesystem::path& dataset, const RunOptions& options, const RunHooks& hooks = {});
/// Runs a source that is already open (its rig must have the cameras the mode needs).
RunResult runPipeline(io::SensorSource& source, const RunOptions& options, const RunHooks& hooks = {});

/// The registered parts, one line each (`dlvins run --list-parts`).
std::string describeParts();

/// Writes odometry.tum (and loop.tum and loops.csv with a loop closer), feature_tracker.csv and
/// estimator_metrics.csv (from RunResult::frames, unless `write_frame_logs` is false: a run that
/// streamed them through RunHooks::on_frame and a FrameLogWriter) and summary.json (with
/// `provenance` when given) into `out`.
void writeRunOutputs(const RunResult& result, const std::filesystem::path& out,
                     const RunProvenance* provenance = nullptr, bool write_frame_logs = true);

}  // namespace dlvins::pipeline
