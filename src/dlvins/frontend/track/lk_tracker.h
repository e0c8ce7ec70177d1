#pragma once
/// \file
/// The LK front-end: an extractor seeds new tracks, pyramidal Lucas-Kanade tracks them from frame
/// to frame (forward-backward checked, fundamental-matrix RANSAC), and left-to-right into cam1
/// (backward checked). The same tracker serves every extractor (gftt_lk, aliked_lk, ...).

#include <map>
#include <memory>
#include <vector>

#include "dlvins/camera/camera_model.h"
#include "dlvins/core/image.h"
#include "dlvins/frontend/extractor.h"
#include "dlvins/frontend/feature_frame.h"

namespace dlvins::frontend {

struct LkTrackerOptions {
  int max_features = 256;          ///< keypoint cap per frame (cam0)
  double min_distance_px = 30.0;   ///< new keypoints keep this far from live tracks [px]
  int window_px = 21;              ///< LK window side [px]
  int pyramid_levels = 3;          ///< LK pyramid levels above the base
  double fb_threshold_px = 0.5;    ///< forward-backward disagreement that rejects a track [px]
  bool ransac = true;              ///< fundamental-matrix RANSAC on temporal tracks
  double ransac_threshold_px = 1.0;  ///< on a virtual 460 px focal plane [px]
  bool stereo = true;              ///< track into cam1 when there is one
  /// cam1 search starts where a point at this depth would appear (through both calibrations) [m].
  double stereo_depth_guess_m = 5.0;
  /// Stereo matches farther than this from their epipolar line are dropped [px]; 0 = no gate.
  double stereo_epipolar_px = 2.0;
  int border_px = 1;               ///< tracks closer than this to the image edge are dropped [px]
  int min_tracks = 15;             ///< fewer cam0 tracks than this is reported as a failure

  void validate() const;
};

class LkTracker {
 public:
  LkTracker(std::vector<camera::CameraCalibration> cameras, std::unique_ptr<Extractor> extractor,
            const LkTrackerOptions& options = {});
  ~LkTracker();

  /// One synchronized frame; images[c] is camera c (size must match its calibration).
  FeatureFrame process(Timestamp t_ns, std::uint64_t seq, const std::vector<const Image8U*>& images);

 private:
  struct State;
  std::vector<camera::CameraCalibration> cameras_;
  std::unique_ptr<Extractor> extractor_;
  LkTrackerOptions options_;
  std::unique_ptr<State> state_;
};

}  // namespace dlvins::frontend
