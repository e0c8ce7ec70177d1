// The Estimator's events (estimator_events.h): assembly of keyframe, state and reset events, and
// the drift correction.
#include "dlvins/estimator/estimator_events.h"

#include "dlvins/estimator/estimator.h"
#include "dlvins/estimator/estimator_frame.h"

namespace dlvins::estimator {

const char* name(KeyframeEvent::Kind kind) {
  switch (kind) {
    case KeyframeEvent::Kind::Entered:
      return "entered";
    case KeyframeEvent::Kind::Marginalized:
      return "marginalized";
    case KeyframeEvent::Kind::Discarded:
      return "discarded";
  }
  return "unknown";
}

void Estimator::setDriftCorrection(const SE3& T_W_odom) {
  const std::lock_guard<std::mutex> lock(drift_mutex_);
  T_W_odom_ = T_W_odom;
}

SE3 Estimator::driftCorrection() const {
  const std::lock_guard<std::mutex> lock(drift_mutex_);
  return T_W_odom_;
}

std::vector<std::uint64_t> Estimator::windowSeqs() const {
  std::vector<std::uint64_t> seqs;
  for (const auto& f : window_)
    if (f->features) seqs.push_back(f->features->seq);
  return seqs;
}

std::vector<EstimatorEvent> Estimator::takeEvents() {
  std::vector<EstimatorEvent> out;
  out.swap(events_);
  return out;
}

KeyframeEvent Estimator::keyframeEvent(std::size_t k, KeyframeEvent::Kind kind) const {
  const Frame& f = *window_[k];
  KeyframeEvent e;
  e.kind = kind;
  e.frame_id = f.id;
  e.features = f.features;
  e.seq = f.features ? f.features->seq : 0;
  e.t_ns = f.t;
  for (int c = 0; c < static_cast<int>(cameras_.size()); ++c) e.T_B_C.push_back(extrinsics(c));
  if (kind == KeyframeEvent::Kind::Discarded) {
    // The window's blocks hold the failed solve: report the last published one.
    e.T_odom_B = f.T_odom_B_published;
  } else {
    e.T_odom_B = T_out_W_ * poseOf(f);
    // Landmarks seen in frame k with depth: anchored in cam0 of their first frame, with the
    // extrinsics the reprojection factors use.
    const int index = static_cast<int>(k);
    for (const auto& [id, l] : features_.landmarks()) {
      if (l.inverse_depth <= 0.0 || l.start_frame > index || l.endFrame() < index) continue;
      const SE3 T_odom_C = T_out_W_ * poseOf(*window_[static_cast<std::size_t>(l.start_frame)]) * e.T_B_C[0];
      e.landmarks.push_back({id, T_odom_C * (l.observations.front().cam0.point / l.inverse_depth)});
    }
  }
  e.T_W_B = T_W_odom_frame_ * e.T_odom_B;
  return e;
}

void Estimator::emitPublished(const StateEstimate& state) {
  if (!options_.emit_events) return;
  for (auto& f : window_) f->T_odom_B_published = T_out_W_ * poseOf(*f);
  events_.push_back(
      StateEvent{window_.back()->id, window_.back()->features ? window_.back()->features->seq : 0, state});
}

void Estimator::emitBeforeSlide(bool keyframe) {
  if (!options_.emit_events || !keyframe) return;
  // The oldest is marginalized. At an initialization it may not have entered yet.
  if (!window_.front()->entered) events_.push_back(keyframeEvent(0, KeyframeEvent::Kind::Entered));
  events_.push_back(keyframeEvent(0, KeyframeEvent::Kind::Marginalized));
}

void Estimator::emitAfterSlide() {
  if (!options_.emit_events) return;
  for (std::size_t k = 0; k + 1 < window_.size(); ++k) {
    if (window_[k]->entered) continue;
    window_[k]->entered = true;
    events_.push_back(keyframeEvent(k, KeyframeEvent::Kind::Entered));
  }
}

void Estimator::emitReset(Timestamp t_ns) {
  if (!options_.emit_events) return;
  T_W_odom_frame_ = driftCorrection();
  for (std::size_t k = 0; k < window_.size(); ++k)
    if (window_[k]->entered) events_.push_back(keyframeEvent(k, KeyframeEvent::Kind::Discarded));
  events_.push_back(ResetEvent{t_ns, resets_, last_failure_});
}

}  // namespace dlvins::estimator
