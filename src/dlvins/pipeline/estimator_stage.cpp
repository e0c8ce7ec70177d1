#include "dlvins/pipeline/estimator_stage.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

namespace dlvins::pipeline {

namespace {

/// A frame the front-end did not track (a bad frame, a skipped or stopping stereo frame).
bool untracked(const FrontendEvent& e) {
  return e.fault && (e.fault->action == FaultAction::Skipped || e.fault->action == FaultAction::Stopped);
}

}  // namespace

EstimatorStage::EstimatorStage(const io::Rig& rig, std::vector<camera::CameraCalibration> cameras,
                               const ImuNoise& noise, estimator::EstimatorOptions options, FaultOptions faults,
                               bool with_events, TimingRecorder& timing, RunResult& result, std::atomic<bool>& stop)
    : rig_(rig),
      estimator_(std::move(cameras), noise,
                 [&] {
                   options.emit_events = options.emit_events || with_events;
                   return options;
                 }()),
      with_events_(with_events),
      timing_(timing),
      r_(result),
      faults_(faults),
      guard_(std::move(faults)),
      stop_(stop) {}

Timestamp EstimatorStage::imuTime(const FrontendEvent& e) const {
  return e.features.t_ns + fromSeconds(estimator_.timeOffset());
}

void EstimatorStage::record(DataFault fault) {
  const int n = ++r_.fault_counts[name(fault.kind)];
  // The first few of a kind in the log, every one counted; a stop always.
  if (n <= 3 || fault.action == FaultAction::Stopped) {
    spdlog::warn("data fault at {}{}", fault.describe(),
                 n == 3 ? fmt::format(" (further {} faults: summary.json)", name(fault.kind)) : "");
  }
  if (fault.action == FaultAction::Stopped) {
    stopped_ = true;
    stop_ = true;
    r_.stopped_by_fault = fault.describe();
  }
  if (n <= RunResult::kListedFaults) r_.faults.push_back(std::move(fault));
}

void EstimatorStage::skip(const FrontendEvent& e, FaultKind kind, bool hold) {
  FrameLog log;
  log.t_ns = e.features.t_ns;
  log.frontend_ms = e.frontend_ms;
  log.features_cam0 = e.features.cameras.empty() ? 0 : e.features.cameras[0].size();
  log.features_cam1 = e.features.cameras.size() > 1 ? e.features.cameras[1].size() : 0;
  log.stats = e.features.stats;
  log.estimated = false;
  log.fault = name(kind);
  if (!untracked(e)) ++r_.frames_in;  // tracked, not estimated
  last_frame_ = e.features.t_ns;       // a frame the camera delivered: no camera gap
  emitRow(std::move(log), hold);
}

void EstimatorStage::emitRow(FrameLog log, bool hold) {
  ++rows_;
  if (hold) beyond_imu_.push_back(held_.size());
  if (hold || !held_.empty()) {
    held_.push_back(std::move(log));  // behind rows whose fault is not settled yet
  } else if (on_frame_) {
    on_frame_(log);
  } else {
    r_.frames.push_back(std::move(log));
  }
  reportProgress();
}

void EstimatorStage::settleHeldRows(FaultKind kind) {
  for (const std::size_t row : beyond_imu_) held_[row].fault = name(kind);
  beyond_imu_.clear();
  for (auto& log : held_) {
    if (on_frame_) {
      on_frame_(log);
    } else {
      r_.frames.push_back(std::move(log));
    }
  }
  held_.clear();
}

void EstimatorStage::reportProgress() {
  if (!on_progress_) return;
  RunProgress p;
  p.frames = rows_;
  p.total = progress_total_;
  p.poses = r_.odometry.size();
  p.resets = r_.failures;
  for (const auto& [kind, n] : r_.fault_counts) p.faults += n;
  p.initialized = estimator_.initialized();
  on_progress_(p);
}

void EstimatorStage::consume(FrontendEvent& e) {
  if (stopped_) return;  // a fault stopped the run: what is still in flight is not used
  if (e.imu) {
    consumeImu(*e.imu);
  } else {
    waiting_.push_back(std::move(e));
  }
  while (!stopped_ && !waiting_.empty()) {
    FrontendEvent& front = waiting_.front();
    if (!untracked(front) && !estimator_.imuReaches(front.features.t_ns)) break;
    handle(front);
    waiting_.pop_front();
  }
  // Frames far beyond the last IMU sample lie in an IMU gap (the source is in time order): kept
  // as log rows only, until the IMU resumes (a gap) or the data ends (the IMU ended).
  const auto last = guard_.last();
  const Timestamp horizon = fromSeconds(faults_.imu_max_gap_s + 0.5);
  while (!stopped_ && last && waiting_.size() > 1 && imuTime(waiting_.back()) > *last + horizon) {
    FrontendEvent& front = waiting_.front();
    if (untracked(front)) {
      handle(front);
    } else {
      skip(front, FaultKind::ImuGap, true);  // the kind is settled when the gap ends
    }
    waiting_.pop_front();
  }
}

void EstimatorStage::handle(FrontendEvent& e) {
  // Every frame the camera delivered counts for camera gaps, estimated or not.
  if (last_frame_ && toSeconds(e.features.t_ns - *last_frame_) > faults_.camera_max_gap_s) {
    DataFault gap{e.features.t_ns, FaultKind::CameraGap, FaultAction::Restarted,
                  fmt::format("{:.3f} s without image frames (limit {:g} s)", toSeconds(e.features.t_ns - *last_frame_),
                              faults_.camera_max_gap_s)};
    if (faults_.camera_gap == "stop") gap.action = FaultAction::Stopped;
    if (faults_.camera_gap == "continue") gap.action = FaultAction::Continued;
    if (gap.action == FaultAction::Restarted) estimator_.restartAfterDataFault(gap.t_ns, gap.detail, true);
    record(gap);
    if (stopped_) return;
  }
  last_frame_ = e.features.t_ns;
  if (untracked(e)) {
    if (e.fault->kind == FaultKind::BadFrame)
      r_.bad_frames.push_back(fmt::format("{}: {}", formatSeconds(e.fault->t_ns), e.fault->detail));
    record(*e.fault);
    skip(e, e.fault->kind);
    return;
  }
  if (e.fault) record(*e.fault);  // tracked despite it (a stereo frame with cam0 alone)
  if (imu_resumed_ && imuTime(e) < *imu_resumed_) {
    skip(e, restart_kind_);  // before the IMU's new time line (a clock jump restarted)
    return;
  }
  estimate(e);
}

void EstimatorStage::consumeImu(const ImuSample& s) {
  switch (guard_.check(s)) {
    case ImuGuard::Verdict::Accept:
      estimator_.addImu(s);
      return;
    case ImuGuard::Verdict::Drop:
      record(guard_.fault());
      return;
    case ImuGuard::Verdict::Stop:
    case ImuGuard::Verdict::Restart:
      break;
  }
  // An IMU gap or clock jump before this sample: the frames found beyond the IMU were in it.
  DataFault fault = guard_.fault();
  std::size_t in_gap = beyond_imu_.size();
  settleHeldRows(fault.kind);
  if (fault.action == FaultAction::Stopped) {
    record(std::move(fault));
    return;
  }
  // Restart: the frames waiting in it cannot be estimated either, and the estimator starts again
  // from this sample, with nothing dead-reckoned across the fault.
  while (!waiting_.empty() && (untracked(waiting_.front()) || imuTime(waiting_.front()) < s.t_ns)) {
    FrontendEvent& front = waiting_.front();
    if (untracked(front)) {
      handle(front);
    } else {
      skip(front, fault.kind);
      ++in_gap;
    }
    waiting_.pop_front();
  }
  fault.detail += fmt::format("; {} frames in it not estimated", in_gap);
  estimator_.restartAfterDataFault(s.t_ns, fault.detail, false);
  record(std::move(fault));
  imu_resumed_ = s.t_ns;
  restart_kind_ = guard_.fault().kind;
  estimator_.addImu(s);
}

void EstimatorStage::finish() {
  if (!stopped_) {
    // Frames after the IMU's last sample: within imu_max_gap_s estimated (the estimator ends
    // their interval at the last sample), beyond it not estimable.
    const auto last = guard_.last();
    std::size_t beyond = beyond_imu_.size();
    std::optional<Timestamp> first_beyond;
    if (!beyond_imu_.empty()) first_beyond = held_[beyond_imu_.front()].t_ns;
    // Once frames were found far beyond the IMU, the ones after them are beyond it too.
    const bool ended = !beyond_imu_.empty();
    for (auto& e : waiting_) {
      if (untracked(e) || (!ended && last && imuTime(e) <= *last + fromSeconds(faults_.imu_max_gap_s))) {
        handle(e);
        if (stopped_) break;
        continue;
      }
      if (!first_beyond) first_beyond = e.features.t_ns;
      skip(e, FaultKind::ImuEnded);
      ++beyond;
    }
    settleHeldRows(FaultKind::ImuEnded);
    if (beyond > 0 && !stopped_) {
      record({*first_beyond, FaultKind::ImuEnded,
              faults_.imu_ended == "stop" ? FaultAction::Stopped : FaultAction::Skipped,
              fmt::format("the IMU stream ended at {}; {} frames after it not estimated",
                          last ? formatSeconds(*last) : std::string("its start"), beyond)});
    }
  }
  waiting_.clear();
  settleHeldRows(FaultKind::ImuEnded);  // stopped while frames were beyond the IMU: logged as such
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
  if (e.fault) log.fault = name(e.fault->kind);
  if (!e.estimate) {
    log.estimated = false;
    emitRow(std::move(log));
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
  emitRow(std::move(log));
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
