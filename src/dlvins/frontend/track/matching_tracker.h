#pragma once
/// \file
/// The matching tracker (`--tracker lg`, `--tracker nn`): every frame the extractor detects up to
/// the cap in cam0 (and cam1, one batch), a matcher (LightGlue or mutual NN) matches the current
/// detections against the previous frame's tracks and, in stereo, against cam1's detections, the
/// temporal pair and the stereo pair as one batch of 2. A matched detection continues its track
/// (same id, length + 1, its descriptor replaces the track's); temporal matches go through the
/// verifier (MAGSAC++ by default), stereo matches through the calibrated stereo gate; unmatched
/// detections start new tracks (best first, away from live tracks, up to the cap).

#include <memory>
#include <optional>
#include <vector>

#include "dlvins/frontend/matcher.h"
#include "dlvins/frontend/tracker.h"
#include "dlvins/frontend/verify/stereo_gate.h"

namespace dlvins::frontend {

class MatchingTracker final : public Tracker {
 public:
  /// `name` is the tracker's registry name ("lg", "nn").
  MatchingTracker(std::string name, std::vector<camera::CameraCalibration> cameras,
                  std::unique_ptr<Extractor> extractor, std::unique_ptr<Matcher> matcher,
                  std::unique_ptr<Verifier> verifier, const TrackerOptions& options = {},
                  const StereoGateOptions& stereo = {});
  ~MatchingTracker() override;

  std::string name() const override { return name_; }
  FeatureFrame track(Timestamp t_ns, std::uint64_t seq, const std::vector<const Image8U*>& images) override;
  Matcher& matcher() { return *matcher_; }

 private:
  std::string name_;
  std::unique_ptr<Extractor> extractor_;
  std::unique_ptr<Matcher> matcher_;
  std::unique_ptr<Verifier> verifier_;
  TrackBook book_;
  std::optional<StereoGate> gate_;  ///< with two cameras
  MatchFeatures prev_;              ///< the previous frame's tracks, in book_.tracks() order
  Mask mask_;                       ///< where new tracks may start (reused)
};

}  // namespace dlvins::frontend
