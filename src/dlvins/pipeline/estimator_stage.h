#pragma once
/// \file
/// The estimator's side of a run (the last stage, on the caller's thread): IMU samples go straight
/// to the estimator, a frame waits until the IMU reaches its IMU time (stamp + td), then it is
/// estimated and logged; with a loop closer, the estimator's keyframe events (with the keyframes'
/// images) are handed on and the loop-closed trajectory is collected.

#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <vector>

#include "dlvins/core/timing.h"
#include "dlvins/estimator/estimator.h"
#include "dlvins/io/source.h"
#include "dlvins/loop/loop_closer.h"
#include "dlvins/pipeline/runner.h"

namespace dlvins::pipeline {

/// What the front-end hands the estimator, in time order.
struct FrontendEvent {
  std::optional<ImuSample> imu;
  frontend::FeatureFrame features;
  std::vector<LazyImage> images;  ///< the frame's, kept only for a loop closer
  double frontend_ms = 0.0;
  bool estimate = true;  ///< false: tracked and logged only (RunOptions::estimate_every)
};

class EstimatorStage {
 public:
  /// `with_events`: a loop closer listens (keyframe events and the loop-closed trajectory).
  EstimatorStage(const io::Rig& rig, std::vector<camera::CameraCalibration> cameras, const ImuNoise& noise,
                 estimator::EstimatorOptions options, bool with_events, TimingRecorder& timing, RunResult& result);

  estimator::Estimator& estimator() { return estimator_; }
  /// Where keyframes go (the loop closer's sink); false from it stops handing them on.
  void setKeyframeSink(std::function<bool(loop::Keyframe&&)> sink) { to_loop_ = std::move(sink); }
  /// Called with every pose as it is estimated (body frame).
  void setPoseSink(std::function<void(Timestamp, const SE3&)> sink) { on_pose_ = std::move(sink); }

  void consume(FrontendEvent& e);
  /// Frames still waiting when the IMU ended first; then the final extrinsics and time offset.
  void finish();

 private:
  void estimate(FrontendEvent& e);
  void forwardEvents();

  const io::Rig& rig_;
  estimator::Estimator estimator_;
  bool with_events_;
  TimingRecorder& timing_;
  RunResult& r_;
  std::deque<FrontendEvent> waiting_;
  Timestamp first_ = -1;
  std::function<bool(loop::Keyframe&&)> to_loop_;
  std::function<void(Timestamp, const SE3&)> on_pose_;
  std::map<std::uint64_t, std::vector<LazyImage>> window_images_;  ///< by seq, the estimator's window frames
};

}  // namespace dlvins::pipeline
