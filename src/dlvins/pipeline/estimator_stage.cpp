#include "dlvins/pipeline/estimator_stage.h"

#include <fmt/format.h>

namespace dlvins::pipeline {

EstimatorStage::EstimatorStage(const io::Rig& rig, std::vector<camera::CameraCalibration> cameras,
                               const ImuNoise& noise, estimator::EstimatorOptions options, bool with_events,
                               TimingRecorder& timing, RunResult& result)
    : rig_(rig),
      estimator_(std::move(cameras), noise,
                 [&] {
                   options.emit_events = options.emit_events || with_events;
                   return options;
                 }()),
      with_events_(with_events),
      timing_(timing),
      r_(result) {}

void EstimatorStage::consume(FrontendEvent& e) {
  if (e.imu) {
    estimator_.addImu(*e.imu);
  } else {
    waiting_.push_back(std::move(e));
  }
  while (!waiting_.empty() && estimator_.imuReaches(waiting_.front().features.t_ns)) {
    estimate(waiting_.front());
    waiting_.pop_front();
  }
}

void EstimatorStage::finish() {
  for (auto& e : waiting_) estimate(e);  // the IMU ended first
  waiting_.clear();
  for (std::size_t c = 0; c < estimator_.cameraCount(); ++c) {
    const SE3 T_I_C = estimator_.extrinsics(static_cast<int>(c));
    r_.extrinsics.push_back(rig_.imuIsBody() ? T_I_C : rig_.imu.T_B_I * T_I_C);
  }
  r_.time_offset_s = estimator_.timeOffset();
}

void EstimatorStage::estimate(FrontendEvent& e) {
  const auto& features = e.features;
  ++r_.frames_in;
  if (first_ < 0) first_ = features.t_ns;
  FrameLog log;
  log.t_ns = features.t_ns;
  log.frontend_ms = e.frontend_ms;
  log.features_cam0 = features.cameras[0].size();
  log.features_cam1 = features.cameras.size() > 1 ? features.cameras[1].size() : 0;
  log.failure = features.failure;
  log.stats = features.stats;
  if (!e.estimate) {
    log.estimated = false;
    r_.frames.push_back(log);
    return;
  }
  if (with_events_) window_images_[features.seq] = std::move(e.images);
  ScopedTimer et(timing_, "estimator");
  const auto state = estimator_.addFrame(features);
  log.estimator_ms = et.stop();
  if (with_events_) {
    forwardEvents();
    std::map<std::uint64_t, std::vector<LazyImage>> kept;
    for (const auto seq : estimator_.windowSeqs())
      if (const auto it = window_images_.find(seq); it != window_images_.end()) kept.insert(*it);
    window_images_ = std::move(kept);
  }
  log.initialized = state.has_value();
  log.metrics = estimator_.lastMetrics();
  if (estimator_.resets() > r_.failures) {
    r_.failures = estimator_.resets();
    r_.reset_reasons.push_back(fmt::format("{}: {}", formatSeconds(features.t_ns), estimator_.lastFailure()));
    log.failure = "estimator reset: " + estimator_.lastFailure();
  }
  if (state) {
    r_.odometry.stamps.push_back(state->t_ns);
    // The estimator works in the IMU frame; the data's ground truth is of its body frame.
    r_.odometry.poses.push_back(rig_.bodyPose(state->T_odom_B));
    if (on_pose_) on_pose_(state->t_ns, r_.odometry.poses.back());
    if (r_.init_time_s < 0.0) r_.init_time_s = toSeconds(features.t_ns - first_);
  }
  r_.frames.push_back(log);
}

void EstimatorStage::forwardEvents() {
  for (auto& event : estimator_.takeEvents()) {
    if (auto* state = std::get_if<estimator::StateEvent>(&event)) {
      r_.loop_closed.stamps.push_back(state->state.t_ns);
      r_.loop_closed.poses.push_back(rig_.bodyPose(state->state.T_W_B));
    } else if (auto* keyframe = std::get_if<estimator::KeyframeEvent>(&event)) {
      loop::Keyframe k{std::move(*keyframe), {}};
      if (const auto it = window_images_.find(k.event.seq); it != window_images_.end()) k.images = it->second;
      ++r_.loop_keyframes;
      if (to_loop_ && !to_loop_(std::move(k))) return;
    }
  }
}

}  // namespace dlvins::pipeline
