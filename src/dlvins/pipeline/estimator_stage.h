#pragma once
/// \file
/// The estimator's side of a run (the last stage, on the caller's thread): IMU samples go straight
/// to the estimator, a frame waits until the IMU reaches its IMU time (stamp + td), then it is
/// estimated and logged; with a loop closer, the estimator's keyframe events (with the keyframes'
/// images) are handed on and the loop-closed trajectory is collected. Faults in the data are
/// caught here, where IMU and frames meet in time order (data_faults.h): IMU samples pass an
/// ImuGuard, frames are checked for camera gaps and for IMU that covers them.

#include <atomic>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <vector>

#include "dlvins/core/timing.h"
#include "dlvins/estimator/estimator.h"
#include "dlvins/io/source.h"
#include "dlvins/loop/loop_closer.h"
#include "dlvins/pipeline/data_faults.h"
#include "dlvins/pipeline/runner.h"

namespace dlvins::pipeline {

/// What the front-end hands the estimator, in time order.
struct FrontendEvent {
  std::optional<ImuSample> imu;
  frontend::FeatureFrame features;
  std::vector<LazyImage> images;  ///< the frame's, kept only for a loop closer
  double frontend_ms = 0.0;
  bool estimate = true;  ///< false: tracked and logged only (RunOptions::estimate_every)
  /// A fault the front-end met at this frame (a bad frame, a missing stereo partner): logged in
  /// order. With action Skipped or Stopped the frame was not tracked (features holds its stamp).
  std::optional<DataFault> fault;
};

class EstimatorStage {
 public:
  /// `with_events`: a loop closer listens (keyframe events and the loop-closed trajectory).
  /// `stop`: set when a fault's policy stops the run (the source is then read no further).
  EstimatorStage(const io::Rig& rig, std::vector<camera::CameraCalibration> cameras, const ImuNoise& noise,
                 estimator::EstimatorOptions options, FaultOptions faults, bool with_events, TimingRecorder& timing,
                 RunResult& result, std::atomic<bool>& stop);

  estimator::Estimator& estimator() { return estimator_; }
  /// Where keyframes go (the loop closer's sink); false from it stops handing them on.
  void setKeyframeSink(std::function<bool(loop::Keyframe&&)> sink) { to_loop_ = std::move(sink); }
  /// Called with every pose as it is estimated (body frame).
  void setPoseSink(std::function<void(Timestamp, const SE3&)> sink) { on_pose_ = std::move(sink); }
  /// Called after every frame; `total`: the frames the source will emit (0 = unknown).
  /// Every frame's row goes here instead of RunResult::frames.
  void setFrameSink(std::function<void(const FrameLog&)> sink) { on_frame_ = std::move(sink); }
  void setProgressSink(std::size_t total, std::function<void(const RunProgress&)> sink) {
    progress_total_ = total;
    on_progress_ = std::move(sink);
  }

  void consume(FrontendEvent& e);
  /// Frames still waiting when the IMU ended first (estimated when within faults.imu_max_gap_s of
  /// its last sample, else an imu_ended fault); then the final extrinsics and time offset.
  void finish();

 private:
  void estimate(FrontendEvent& e);
  void forwardEvents();
  void consumeImu(const ImuSample& s);
  /// A frame whose IMU is there (or that needs none): checked for a camera gap, then logged,
  /// skipped or estimated.
  void handle(FrontendEvent& e);
  /// Logs `fault` (summary.json, the log); a Stopped one stops the run.
  void record(DataFault fault);
  /// A frame that is not estimated because of a fault (a row in the per-frame CSV); `hold`: its
  /// fault is not settled yet (a frame beyond the IMU: a gap, or the IMU's end).
  void skip(const FrontendEvent& e, FaultKind kind, bool hold = false);
  /// Hands a frame's row on (RunHooks::on_frame, else RunResult::frames), in order: behind held rows.
  void emitRow(FrameLog log, bool hold = false);
  /// The held rows get their fault `kind` and go out.
  void settleHeldRows(FaultKind kind);
  /// The frame's IMU time (stamp + the current time offset).
  Timestamp imuTime(const FrontendEvent& e) const;

  const io::Rig& rig_;
  estimator::Estimator estimator_;
  bool with_events_;
  TimingRecorder& timing_;
  RunResult& r_;
  std::deque<FrontendEvent> waiting_;
  Timestamp first_ = -1;
  FaultOptions faults_;
  ImuGuard guard_;
  std::atomic<bool>& stop_;
  bool stopped_ = false;                 ///< a fault stopped the run: everything after it is ignored
  std::optional<Timestamp> imu_resumed_;  ///< the first IMU sample after the last IMU restart
  std::optional<Timestamp> last_frame_;   ///< stamp of the last frame handled
  FaultKind restart_kind_ = FaultKind::ImuGap;  ///< the fault of the last IMU restart
  /// Rows of frames found beyond the last IMU sample (their fault not settled yet), and the rows
  /// after them; beyond_imu_ indexes held_.
  std::vector<FrameLog> held_;
  std::vector<std::size_t> beyond_imu_;
  std::size_t rows_ = 0;  ///< rows handed on or held
  std::function<bool(loop::Keyframe&&)> to_loop_;
  std::function<void(Timestamp, const SE3&)> on_pose_;
  std::function<void(const RunProgress&)> on_progress_;
  std::function<void(const FrameLog&)> on_frame_;
  std::size_t progress_total_ = 0;
  void reportProgress();
  std::map<std::uint64_t, std::vector<LazyImage>> window_images_;  ///< by seq, the estimator's window frames
};

}  // namespace dlvins::pipeline
