#pragma once
/// \file
/// The LK tracker (`--tracker lk`): an extractor seeds new tracks, pyramidal Lucas-Kanade
/// tracks them from frame to frame (forward-backward checked, then the verifier), and left to
/// right into cam1 (forward-backward checked, epipolar gate). The same tracker serves every
/// extractor (gftt_lk, aliked_lk, ...).

#include <memory>
#include <vector>

#include "dlvins/frontend/tracker.h"

namespace dlvins::frontend {

class LkTracker final : public Tracker {
 public:
  LkTracker(std::vector<camera::CameraCalibration> cameras, std::unique_ptr<Extractor> extractor,
            std::unique_ptr<Verifier> verifier, const TrackerOptions& options = {}, const LkOptions& lk = {});
  /// With the default verifier (fm_ransac).
  LkTracker(std::vector<camera::CameraCalibration> cameras, std::unique_ptr<Extractor> extractor,
            const TrackerOptions& options = {}, const LkOptions& lk = {});
  ~LkTracker() override;

  std::string name() const override { return "lk"; }
  FeatureFrame track(Timestamp t_ns, std::uint64_t seq, const std::vector<const Image8U*>& images) override;

 private:
  struct Pyramids;
  /// Forward LK from `from` to `to` (starting at `to_pts` when `guess`), then backward; keeps
  /// points whose both directions converged and agree within fb_threshold_px.
  std::vector<bool> trackForwardBackward(const Pyramids& from, const Pyramids& to,
                                         const std::vector<Eigen::Vector2f>& from_pts,
                                         std::vector<Eigen::Vector2f>& to_pts, bool guess) const;

  std::unique_ptr<Extractor> extractor_;
  std::unique_ptr<Verifier> verifier_;
  LkOptions lk_;
  TrackBook book_;
  std::unique_ptr<Pyramids> prev_, cur_, right_;
};

}  // namespace dlvins::frontend
